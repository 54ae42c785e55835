"""pad-design: design, verify and ship the vector control of a piezoelectric actuator drive."""

__version__ = "0.1.0"
