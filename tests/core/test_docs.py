from pathlib import Path

from grasplab_core.spec import spec_as_markdown


def test_schema_doc_is_current():
    doc = (Path(__file__).resolve().parents[2] / "docs" / "schema.md").read_text()
    assert doc.split("<!-- spec -->\n", 1)[1] == spec_as_markdown(), "run `make docs` and commit docs/schema.md"
