"""The README's hidden-surface table is generated (tools.three_d_table) and says what the code does."""
from pathlib import Path

from tools.three_d_table import hidden_surface_table

README = Path(__file__).resolve().parent.parent.parent / "README.md"


def test_the_readmes_hidden_surface_table_is_generated():
    text = README.read_text()
    block = text.split("<!-- three-d-table -->\n", 1)[1].split("<!-- /three-d-table -->", 1)[0]
    table = hidden_surface_table()
    assert block.strip() == table.strip()
    rows = [r.split(" | ") for r in table.splitlines()[2:]]
    # the Z-buffer and Warnock's agree everywhere; painter's fails on both of the notes' cases
    assert all(r[2] == "0" for r in rows if r[1] in ("zbuffer", "warnock"))
    assert all(int(r[2]) > 0 for r in rows if r[1] == "painter" and "sphere" not in r[0])
    assert all(r[4].rstrip(" |").replace(",", "").isdigit() for r in rows if r[1] != "warnock")
