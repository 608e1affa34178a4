"""gaitlab — gait-biomechanics analysis for prosthesis research.

Units are SI everywhere inside the package (m, s, N, N·m, rad, kg); readers convert
on the way in and reports convert on the way out.
"""

__version__ = "0.1.0"
