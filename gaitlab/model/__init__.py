"""Body models: segment tables (:mod:`.anthropometry`) and the sagittal 7-link Pinocchio model (:mod:`.sagittal`)."""

from gaitlab.model.sagittal import BodyParameters, SagittalModel, Segment, build_model, to_urdf

__all__ = ["BodyParameters", "SagittalModel", "Segment", "build_model", "to_urdf"]
