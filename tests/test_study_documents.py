"""The studies' shared document: each writes its own section of docs/tuning-study.md."""

from __future__ import annotations

from tuning.analysis.tuning_report import VEHICLE_HEADING, replace_section


def test_a_section_is_replaced_in_place_and_the_rest_of_the_document_kept(tmp_path):
    path = tmp_path / "study.md"
    path.write_text("# Title\n\n## roll\n\nrow\n\n## Second\n\nold\n### sub\nold too\n\n"
                    "## After\n\nkept\n")
    replace_section(path, "## Second", ["## Second", "", "new"])
    assert path.read_text() == "# Title\n\n## roll\n\nrow\n\n## Second\n\nnew\n## After\n\nkept\n"


def test_a_missing_section_is_appended_after_a_blank_line(tmp_path):
    path = tmp_path / "study.md"
    path.write_text("# Title\n\n## roll\n\nrow\n")
    replace_section(path, VEHICLE_HEADING, [VEHICLE_HEADING, "", "first"])
    replace_section(path, VEHICLE_HEADING, [VEHICLE_HEADING, "", "second", "### sub", "x"])
    assert path.read_text() == (f"# Title\n\n## roll\n\nrow\n\n{VEHICLE_HEADING}\n\nsecond\n"
                                "### sub\nx\n")
    fresh = replace_section(tmp_path / "new.md", VEHICLE_HEADING, [VEHICLE_HEADING, "", "only"])
    assert fresh.read_text() == f"{VEHICLE_HEADING}\n\nonly\n"
