"""The paper's published figures (Tables 6-14), transcribed for side-by-side reports.

Step tables: (rise time s, overshoot %, settling time s, best objective J) per preset, derived
from the full tuning tables (Tables 6-9). Gain tables: Tables 10-12.
Tracking tables: per axis (MSE m^2, NRMSE %, goodness %). Table 7 (pitch) repeats Table 6
(roll) digit for digit in the print; it is transcribed as printed.
"""

from __future__ import annotations

TRACKING_TABLES = {
    "triangle": ("Table 13", {
        "pd-ga": {"x": (0.0009, 0.73, 99.27), "y": (0.0012, 1.66, 98.34), "z": (0.0097, 1.13, 97.72)},
        "pd-pso": {"x": (0.0009, 0.74, 99.26), "y": (0.0009, 1.48, 98.52), "z": (0.0097, 1.13, 97.72)},
        "bsc-ga": {"x": (0.0068, 2.04, 97.96), "y": (0.0273, 8.61, 91.39), "z": (0.0014, 0.43, 99.12)},
        "bsc-pso": {"x": (0.0074, 2.12, 97.88), "y": (0.0246, 8.14, 91.86), "z": (0.0014, 0.43, 99.12)},
        "smc-ga": {"x": (0.0016, 0.96, 99.04), "y": (0.0011, 1.63, 98.37), "z": (0.0029, 0.61, 98.76)},
        "smc-pso": {"x": (0.0018, 1.02, 98.98), "y": (0.0014, 1.78, 98.22), "z": (0.0029, 0.62, 98.75)}}),
    "helix": ("Table 14", {
        "pd-ga": {"x": (0.0188, 2.45, 97.55), "y": (0.0156, 2.29, 97.71), "z": (0.0098, 0.44, 99.05)},
        "pd-pso": {"x": (0.0191, 2.47, 97.53), "y": (0.012, 2.0, 98.0), "z": (0.0098, 0.44, 99.05)},
        "bsc-ga": {"x": (0.3168, 10.87, 89.13), "y": (0.289, 10.64, 89.34), "z": (0.0016, 0.18, 99.61)},
        "bsc-pso": {"x": (0.3353, 11.21, 88.78), "y": (0.2643, 10.13, 89.85), "z": (0.0016, 0.18, 99.61)},
        "smc-ga": {"x": (0.0016, 0.71, 99.29), "y": (0.0012, 0.61, 99.39), "z": (0.0089, 0.42, 99.09)},
        "smc-pso": {"x": (0.0019, 0.75, 99.25), "y": (0.0014, 0.67, 99.33), "z": (0.0089, 0.42, 99.09)}}),
}

# Tables 6-9 in full: (best J, mean J, standard deviation, average computing time min,
# rise time s, overshoot %, settling time s) per controller and algorithm, as printed.
TUNING_TABLES = {
    "roll": ("Table 6", {
        "pd-ga": (3.89187, 3.90278, 0.01139, 10.02, 0.061, 0.0, 0.111),
        "pd-pso": (3.89206, 3.89762, 0.00723, 1.93, 0.061, 0.0, 0.111),
        "bsc-ga": (2.55844, 2.5618, 0.00324, 7.56, 0.051, 0.0, 0.094),
        "bsc-pso": (2.56584, 2.56717, 0.00134, 3.7, 0.052, 0.0, 0.094),
        "smc-ga": (10.13309, 11.57198, 1.87204, 11.21, 0.138, 0.0, 0.241),
        "smc-pso": (10.22139, 11.14991, 1.06096, 7.67, 0.138, 0.0, 0.241)}),
    "pitch": ("Table 7", {
        "pd-ga": (3.89187, 3.90278, 0.01139, 19.34, 0.061, 0.0, 0.111),
        "pd-pso": (3.89206, 3.89762, 0.00723, 3.89, 0.061, 0.0, 0.111),
        "bsc-ga": (2.55844, 2.5618, 0.00324, 15.89, 0.051, 0.0, 0.094),
        "bsc-pso": (2.56584, 2.56717, 0.00134, 3.99, 0.052, 0.0, 0.094),
        "smc-ga": (10.13309, 11.57198, 1.87204, 11.22, 0.138, 0.0, 0.241),
        "smc-pso": (10.22139, 11.14991, 1.06096, 7.69, 0.138, 0.0, 0.241)}),
    "yaw": ("Table 8", {
        "pd-ga": (39.55843, 41.58047, 0.85551, 8.91, 0.189, 0.0, 0.337),
        "pd-pso": (39.43105, 39.79369, 1.00944, 4.66, 0.189, 0.0, 0.326),
        "bsc-ga": (39.569, 39.57475, 0.00631, 6.45, 0.198, 0.0, 0.355),
        "bsc-pso": (39.57773, 39.5853, 0.00373, 4.28, 0.196, 0.0, 0.351),
        "smc-ga": (52.65907, 55.06883, 3.28271, 4.93, 0.328, 0.4, 0.514),
        "smc-pso": (52.75427, 53.77765, 0.74082, 3.98, 0.314, 0.1, 0.508)}),
    "altitude": ("Table 9", {
        "pd-ga": (916.05901, 916.05954, 0.00051, 6.24, 0.461, 5.9, 1.142),
        "pd-pso": (916.06168, 916.0893, 0.04788, 1.92, 0.461, 5.9, 1.142),
        "bsc-ga": (550.49708, 551.42031, 2.44355, 4.34, 0.466, 6.5, 1.184),
        "bsc-pso": (550.49708, 550.56088, 0.08678, 2.44, 0.466, 6.5, 1.184),
        "smc-ga": (793.10311, 888.21495, 111.88848, 6.14, 0.754, 0.0, 1.464),
        "smc-pso": (797.4567, 823.99621, 19.36555, 1.85, 0.756, 0.0, 1.464)}),
}

# Tables 10-12 as printed: two gains per loop (PD kp, kd; SMC k1, k2; BSC c1, c2).
GAIN_TABLES = {
    "pd": ("Table 10", {
        "ga": {"roll": (100, 3.21), "pitch": (100, 3.21), "yaw": (7.76, 0.86),
               "altitude": (100, 20.84), "x": (10.12, 5.97), "y": (10.61, 6.07)},
        "pso": {"roll": (100, 3.21), "pitch": (100, 3.21), "yaw": (6.59, 0.75),
                "altitude": (100, 20.84), "x": (10.06, 5.92), "y": (11.98, 6.60)}}),
    "smc": ("Table 11", {
        "ga": {"roll": (92.59, 72.72), "pitch": (92.59, 72.72), "yaw": (17.44, 17.16),
               "altitude": (100, 5.15), "x": (11, 6.60), "y": (11.39, 6.60)},
        "pso": {"roll": (90.26, 96.37), "pitch": (70.26, 96.37), "yaw": (18.11, 17.04),
                "altitude": (5.15, 100), "x": (10.56, 6.25), "y": (11.88, 6.87)}}),
    "bsc": ("Table 12", {
        "ga": {"roll": (13.98, 99.29), "pitch": (13.98, 99.29), "yaw": (3.77, 18.22),
               "altitude": (3.18, 68.02), "x": (7.43, 4.57), "y": (8.91, 5.08)},
        "pso": {"roll": (13.99, 100), "pitch": (13.99, 100), "yaw": (4.09, 20.79),
                "altitude": (3.17, 49.06), "x": (6.80, 4.35), "y": (8, 4.71)}}),
}

# The gains each controller flies in the paper's reading (docs/paper-reproduction.md): the
# print's Tables 11 and 12 trade places, so SMC's are the table captioned BSC and BSC's the one
# captioned SMC. What our tuning results are compared with.
READ_GAIN_TABLES = {"pd": GAIN_TABLES["pd"],
                    "smc": ("Table 12 (captioned BSC)", GAIN_TABLES["bsc"][1]),
                    "bsc": ("Table 11 (captioned SMC)", GAIN_TABLES["smc"][1])}

# The step characteristics of Tables 6-9 and the best J: (rise s, overshoot %, settling s, J).
STEP_TABLES = {loop: (table, {key: (row[4], row[5], row[6], row[0]) for key, row in rows.items()})
               for loop, (table, rows) in TUNING_TABLES.items()}

# a step row is reproduced when rise and settling time are within 20 % of the print and the
# overshoot within 2 percentage points (issue 12's criterion)
STEP_TIME_TOLERANCE = 0.20
STEP_OVERSHOOT_TOLERANCE_PCT = 2.0


def step_row_matches(rise_s: float | None, overshoot_pct: float | None, settling_s: float | None,
                     paper: tuple[float, float, float, float]) -> bool:
    """Whether a flown step (rise s, overshoot %, settling s) reproduces a ``STEP_TABLES`` row."""
    if None in (rise_s, overshoot_pct, settling_s):
        return False
    rise, over, settle, _ = paper
    return (abs(rise_s - rise) <= STEP_TIME_TOLERANCE * rise
            and abs(settling_s - settle) <= STEP_TIME_TOLERANCE * settle
            and abs(overshoot_pct - over) <= STEP_OVERSHOOT_TOLERANCE_PCT)
