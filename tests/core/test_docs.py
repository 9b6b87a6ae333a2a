from pathlib import Path

from grasplab_core.artefacts import spec_as_markdown as artefacts_markdown
from grasplab_core.spec import spec_as_markdown


def test_schema_doc_is_current():
    """The stores' tables, then the artefact kinds' (``make docs``)."""
    doc = (Path(__file__).resolve().parents[2] / "docs" / "schema.md").read_text()
    assert doc.split("<!-- spec -->\n", 1)[1] == spec_as_markdown() + "\n" + artefacts_markdown(), \
        "run `make docs` and commit docs/schema.md"
