"""The ST-450 plant: airframe parameters, rigid-body dynamics, BLDC motors and ESCs, wind."""
