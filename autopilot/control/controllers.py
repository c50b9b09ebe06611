"""The controller registry and one control tick for a batch of vehicles: measurement, outer
loop, inner law, saturation, mixer.

``REGISTRY`` is the one list of inner-loop controllers. A controller's integer kind (the
``kind`` argument of ``control_batch``, ``FlightController.kind``) is its index here; its name,
gain file layout, packed gains, parameter names and default preset all come from its
``Controller`` record (``registration``). Adding a controller is a law module (loop class, law
kernel, record), its preset in ``autopilot/presets/`` and one line in ``REGISTRY``.

Why the registry lives in this file and not in a module of its own: numba's on-disk cache
(``cache=True``, ``link.jit``) invalidates a cached kernel only when its own source file
changes, not when a function it calls or a global it reads changes elsewhere. ``control_batch``
compiles the dispatch over the registry into itself; with the registry in this file, adding or
reordering a controller edits this file and so recompiles ``control_batch`` (and a stale
dispatch can never be loaded from the cache). Editing a law module's kernel still needs the
cache cleared (``*.nbi``, ``*.nbc``), as for every other kernel.
"""

from __future__ import annotations

import inspect
from typing import Callable

import numpy as np

from autopilot.control import bsc, pd, smc
from autopilot.control.inner import loop_errors, measurement
from autopilot.control.layout import (M_ANGLE_SCALE, N_MEAS, N_REF, O_INT_X, O_INT_Y, O_ROLL_SP,
                                      O_XY_HELD, R_EUL, R_EUL_ACC, R_EUL_RATE)
from autopilot.control.mixer import mix, saturate
from autopilot.control.outer import limit_climb_rate, limit_horizontal_speed, position_law
from autopilot.control.registration import Controller
from link.jit import kernel

REGISTRY: tuple[Controller, ...] = (
    pd.CONTROLLER,
    smc.CONTROLLER,
    bsc.CONTROLLER,
)

def call_law(kind: int, meas: np.ndarray, e: np.ndarray, de: np.ndarray, acc_ref: np.ndarray,
             g: np.ndarray, model: np.ndarray, out: np.ndarray) -> None:
    """Run the law of controller ``kind`` (its index in ``REGISTRY``) into ``out``.

    In Python this indexes the registry. In ``control_batch`` the call is replaced by the
    if/elif chain of ``dispatch_source`` (a kernel cannot index a tuple of functions).
    """
    REGISTRY[kind].law(meas, e, de, acc_ref, g, model, out)


def dispatch_source(n_laws: int, kind: str = "kind",
                    args: str = "meas, e, de, acc_ref, g, model, out") -> str:
    """The if/elif chain that calls law ``k`` when ``kind == k``, with ``args``.

    The last law also takes any other kind, as a hand-written chain would (the callers only
    pass registered kinds), so every path writes the inputs.
    """
    if n_laws == 1:
        return f"law0({args})\n"
    lines = []
    for k in range(n_laws):
        lines.append(f"if {kind} == 0:" if k == 0 else
                     "else:" if k == n_laws - 1 else f"elif {kind} == {k}:")
        lines.append(f"    law{k}({args})")
    return "\n".join(lines) + "\n"


def _expand_dispatch(template: Callable[..., None]) -> Callable[..., None]:
    """``template`` with its ``call_law(kind, ...)`` line replaced by ``dispatch_source``,
    compiled as a kernel of this file.

    The chain must sit in the body of the loop itself: behind a function boundary (a kernel,
    an ``overload``, even one inlined by numba) the seven arrays it passes cost reference
    counts that made a control tick 50 % slower. The generated code carries this file's name
    and line numbers, so numba caches it with this file and tracebacks point here.
    """
    lines, first = inspect.getsourcelines(template)
    out = []
    for line in lines:
        call = line.strip()
        if call.startswith("call_law("):
            indent = line[:len(line) - len(line.lstrip())]
            kind, args = call[len("call_law("):-1].split(", ", 1)
            chain = dispatch_source(len(REGISTRY), kind, args).splitlines()
            out += [f"{indent}{c}\n" for c in chain]
        else:
            out.append(line)
    source = "\n" * (first - 1) + "".join(out)
    namespace = {**globals(), **{f"law{k}": c.law for k, c in enumerate(REGISTRY)}}
    exec(compile(source, __file__, "exec"), namespace)
    return kernel(namespace[template.__name__])


def control_batch(kind: int, odom: np.ndarray, ref: np.ndarray, gains: np.ndarray,
                  model: np.ndarray, run_outer: bool, position_control: bool,
                  outer_state: np.ndarray, u_out: np.ndarray, command_out: np.ndarray) -> None:
    """Compute virtual inputs ``u_out`` (N, 4) and motor commands ``command_out`` (N, 4).

    ``kind`` is the controller's index in ``REGISTRY``; ``odom`` (N, 13) and ``ref`` (N, 18) as
    in ``autopilot.control.layout``; ``gains`` (N, 18). With ``position_control`` the roll/pitch
    references come from the outer loop, recomputed when ``run_outer`` and held in
    ``outer_state`` (N, O_COUNT; layout ``O_*``) between outer ticks; without it the outer
    loop's error integrals and its limited setpoint are reset, so a position hold starts from
    none and from where the vehicle is. The altitude reference is first held to the climb and
    descent rate limits (``limit_climb_rate``), the horizontal one, on outer ticks, to the
    horizontal limits (``limit_horizontal_speed``).
    Compiled with the ``call_law`` line expanded into the registry's if-chain
    (``_expand_dispatch``).
    """
    meas = np.empty(N_MEAS)
    r = np.empty(N_REF)
    e, de, acc = np.empty(4), np.empty(4), np.empty(4)
    for n in range(odom.shape[0]):
        measurement(odom[n], meas)
        r[:] = ref[n]
        limit_climb_rate(r, meas[2], outer_state[n], model)
        if position_control:
            if run_outer:
                limit_horizontal_speed(r, meas[0], meas[1], outer_state[n], model)
                position_law(meas, r, gains[n], model, outer_state[n])
            for i in range(2):
                r[R_EUL + i] = outer_state[n, O_ROLL_SP + i]
                r[R_EUL_RATE + i] = 0.0
                r[R_EUL_ACC + i] = 0.0
        else:
            outer_state[n, O_INT_X] = 0.0
            outer_state[n, O_INT_Y] = 0.0
            outer_state[n, O_XY_HELD] = 0.0
        loop_errors(meas, r, e, de, acc, model[M_ANGLE_SCALE])
        u = u_out[n]
        call_law(kind, meas, e, de, acc, gains[n], model, u)
        saturate(u, model)
        mix(u, model, command_out[n])


control_batch = _expand_dispatch(control_batch)
