"""The one way the project compiles its hot kernels.

``error_model="numpy"`` lets a division by zero give inf/NaN instead of raising, which removes a
branch from every division in the physics and control laws (NaNs are caught at the edges: the
mixer and the scoring). Compiled code is cached next to the sources.
"""

from numba import njit

kernel = njit(cache=True, error_model="numpy")
