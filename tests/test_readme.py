"""The README's examples work as written."""

import json
import re
from pathlib import Path

from ctograph.cli import main

README = (Path(__file__).resolve().parents[1] / "README.md").read_text()


def _blocks(language):
    return re.findall(rf"```{language}\n(.*?)```", README, flags=re.S)


def test_the_python_examples_run():
    namespace = {}
    blocks = _blocks("python")
    assert len(blocks) >= 2
    for code in blocks:
        exec(compile(code, "README.md", "exec"), namespace)  # noqa: S102
    assert 0.0 <= namespace["result"].rho <= 1.0 and namespace["other"].counts.size == 1500


def test_the_run_file_example_runs_with_its_override(tmp_path, capsys):
    (toml,) = _blocks("toml")
    path = tmp_path / "run.toml"
    path.write_text(toml)
    assert main(["run", "--config", str(path), "--param", "n_candidates=200", "--json",
                 "--steps", "40"]) == 0  # fmt: skip
    out = json.loads(capsys.readouterr().out)
    assert out["algorithm"] == "hc" and out["params"]["n_candidates"] == 200
    assert "ctograph run --config run.toml --param n_candidates=200" in README
