"""Prosthesis models: AVSPA variable-stiffness ankle (:mod:`.avspa`), SEA transtibial design with
its controllers and state machine (:mod:`.sea`), admittance control (:mod:`.admittance`), and the
gait input they are driven by (:mod:`.gait_input`)."""
