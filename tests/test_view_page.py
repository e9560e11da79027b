"""The view's page without a browser: what ``view`` accepts (fk output without t, an .html name only, a results
file's columns) and names that look like the page's own placeholders kept as text (the browser tests are in
test_view.py)."""

import json

from samples import MACHINE
from test_cli import assert_clean_error, run, write_states


def test_view_accepts_fk_output_without_t(capsys, tmp_path):
    states = write_states(tmp_path, "H,l_Y,l_S\n0,2100,1538\n100,2150,1600\n")
    res = tmp_path / "r.csv"
    assert run(capsys, "fk", "-m", "paper-2016", "--states", str(states), "--out", str(res))[0] == 0
    code, _, err = run(capsys, "view", "--results", str(res), "--out", str(tmp_path / "v.html"))
    assert code == 0, err
    assert "frames are numbered by state" in (tmp_path / "v.html").read_text()


def test_a_placeholder_in_a_name_does_not_break_the_page(capsys, tmp_path):
    machine = tmp_path / "m.toml"
    machine.write_text(MACHINE.replace('name = "two-picks"', 'name = "__SCRIPT__ __DATA__ </script>"')
                       .replace('name = "a"', 'name = "__PLOTLY__"'))
    out = tmp_path / "v.html"
    assert run(capsys, "view", "-m", str(machine), "--out", str(out))[0] == 0
    page = out.read_text()
    data = page.split('<script type="application/json" id="rh-data">')[1].split("</script>")[0]
    decoded = json.loads(data)
    assert decoded["pick_names"][0] == "__PLOTLY__" and "__SCRIPT__" in decoded["title"]
    assert page.count("window.rhView = view") == 1  # the page's script is in it once, where it belongs


def test_view_needs_an_html_name(capsys, tmp_path):
    code, _, err = run(capsys, "view", "--out", str(tmp_path / "view.txt"))
    assert_clean_error(code, err, "view.txt", ".html")
    assert not (tmp_path / "view.txt").exists()


def test_view_refuses_a_duplicated_results_column_and_numbers_as_text(capsys, tmp_path):
    dup = write_states(tmp_path, "t,pick,l_Y,l_S,H,l_Y\n0,paper,2100,1538,0,2100\n", name="dup.csv")
    code, _, err = run(capsys, "view", "--results", str(dup), "--out", str(tmp_path / "v.html"))
    assert_clean_error(code, err, "dup.csv", "duplicate column(s) l_Y")
    text = write_states(tmp_path, 't,pick,l_Y,l_S,H\n0,paper,"2,096",1538,0\n', name="text.csv")
    code, _, err = run(capsys, "view", "--results", str(text), "--out", str(tmp_path / "v.html"))
    assert_clean_error(code, err, "text.csv", "column l_Y holds")
