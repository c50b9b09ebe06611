"""The paper reading of the SMC and BSC presets (issue 12, docs/paper-reproduction.md): the
step rows of Tables 6-9 that the presets reproduce, and the matching rule of the report."""

import pytest

from autopilot.control.gains import load_gains, with_derived_laws
from autopilot.model import load_model
from plant.airframe import load_airframe
from tuning.analysis.paper_report import step_rows
from tuning.analysis.paper_tables import step_row_matches

ROW = (0.100, 5.0, 0.200, 1.0)  # rise s, overshoot %, settling s, J


@pytest.mark.parametrize(("rise", "over", "settle", "matches"), [
    (0.100, 5.0, 0.200, True),
    (0.120, 5.0, 0.200, True),     # +20 % rise: still within
    (0.1201, 5.0, 0.200, False),   # beyond 20 %
    (0.080, 5.0, 0.160, True),     # -20 % both
    (0.100, 7.0, 0.200, True),     # +2 points
    (0.100, 7.01, 0.200, False),
    (0.100, 5.0, 0.2401, False),
    (None, 5.0, 0.200, False),     # no rise: diverged
])
def test_a_row_matches_within_20_percent_and_2_points(rise, over, settle, matches):
    assert step_row_matches(rise, over, settle, ROW) is matches


def _rows(gains_of) -> dict[str, bool]:
    rows = step_rows(load_airframe(), load_model(), gains_of)
    return {f"{row.loop} {row.preset}": row.matched for row in rows}


def test_the_paper_presets_reproduce_the_step_rows():
    rows = _rows(load_gains)
    missed = [row for row, ok in rows.items() if not ok]
    assert len(rows) == 24 and len(missed) <= 2, missed  # issue 12: 22 of 24 at least (24 now)


def test_the_same_gains_on_the_derived_laws_do_not():
    """The b factors and the printed SMC law are what make the rows: the presets' own gains on
    the project's derived laws reproduce PD's 8 rows and few others."""
    rows = _rows(lambda name: with_derived_laws(load_gains(name)))
    assert sum(rows.values()) <= 14, rows
    assert all(ok for row, ok in rows.items() if " pd-" in row)
