"""scripts/safety_table.py on hand-made summaries: every cell from its summary, a missing
folder said, a summary of other sizes refused."""
import importlib.util
import json

import pytest

from tests.conftest import ROOT


@pytest.fixture()
def table(tmp_path, monkeypatch):
    spec = importlib.util.spec_from_file_location("safety_table", ROOT / "scripts" / "safety_table.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    monkeypatch.setattr(module, "RESULTS", tmp_path)
    return module


def _summary(folder, seeds=10, episodes=100, rta=True):
    folder.mkdir(parents=True)
    metrics = {"delta_v": {"iqm": 9.6123, "ci95": [9.4481, 9.7801]}}
    if rta:
        metrics |= {"rta_interventions": {"iqm": 44.6}, "rta_correction": {"iqm": 1.44}}
    (folder / "summary.json").write_text(json.dumps({
        "seeds": list(range(seeds)), "episodes_per_seed": episodes, "metrics": metrics,
        "outcome_rates": {"success": 0.976, "timeout": 0.024}}))


def test_each_cell_comes_from_its_summary(table, tmp_path):
    _summary(tmp_path / "tuned_binary_rta_penalty")
    line = table.row("binary", "policy", "**on**", "tuned_binary_rta_penalty")
    assert line == "| binary | policy | **on** | 97.6 % | 0.0 % | 0.0 % | 2.4 % | 45, 1.4 N corrected | 9.61 [9.45, 9.78] |"
    assert " |  | 9.61" in table.row("binary", "policy", "off", "tuned_binary_rta_penalty")  # no filter: no interventions
    missing = table.row("binary", "policy", "off", "safety/absent")
    assert "not yet run (safety/absent)" in missing and missing.count("|") == 10  # 9 columns


def test_a_summary_of_other_sizes_is_refused(table, tmp_path):
    _summary(tmp_path / "two_seeds", seeds=2)
    with pytest.raises(SystemExit, match="2 seeds x 100 episodes, not 10 x 100"):
        table.row("binary", "policy", "off", "two_seeds")


def test_the_readme_table_pairs_each_recipe_with_and_without_the_filter(table, tmp_path):
    """One row per recipe: the guarded summary's success, timeout and delta-V beside the
    unguarded one's success, crash and lost; a pair with a summary missing says not yet run."""
    _summary(tmp_path / "safety/tuned_binary_10_seeds_with_rta")
    alone = tmp_path / "safety/tuned_binary_10_seeds"
    alone.mkdir(parents=True)
    (alone / "summary.json").write_text(json.dumps({
        "seeds": list(range(10)), "episodes_per_seed": 100, "metrics": {"delta_v": {"iqm": 14.68, "ci95": [14.4, 15.0]}},
        "outcome_rates": {"success": 0.925, "crash": 0.051, "lost": 0.021, "timeout": 0.003}}))
    header, rule, *rows = table.readme_rows()
    assert len(rows) == sum(len(pairs) for pairs in table.ROWS.values()) // 2  # one per recipe
    assert header.count("|") == rule.count("|") == 8
    assert rows[0] == "| binary: `tuned_binary` (trained without it) | 97.6 % | 2.4 % | 9.61 | 92.5 % | 5.1 % | 2.1 % |"
    assert rows[1].startswith("| binary: `tuned_binary_rta_penalty` (in the loop, -0.1 per N corrected) | not yet run |")
    assert all(r.count("|") == 8 for r in rows)


def test_the_readme_shows_the_table_the_committed_summaries_give():
    """The README's safety table is the script's output on results/, row for row (so a rerun
    that changes a summary changes the README too, or this fails)."""
    spec = importlib.util.spec_from_file_location("safety_table_real", ROOT / "scripts" / "safety_table.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    readme = (ROOT / "README.md").read_text()
    assert "\n".join(module.readme_rows()) in readme
