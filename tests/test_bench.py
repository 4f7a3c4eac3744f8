import json

import pytest

from resect.cli import main


def test_bench_paper_writes_results_and_figures(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    out = tmp_path / "wz"
    assert main(["bench", "paper", "wang-zhao", "--trials", "2", "--out", str(out), "--methods", "epnp"]) == 0
    report = json.loads((out / "results.json").read_text())
    assert report["trials"] == 2
    experiments = {c["experiment"] for c in report["cells"]}
    assert experiments == {"points", "noise", "tilt"}
    cell = report["cells"][0]["methods"]
    assert "epnp" in cell and "lm-from-truth" in cell
    assert cell["epnp"]["trials"] == 2
    for name in ("fig6_7_points.png", "fig8_9_noise.png", "fig10_tilt.png"):
        assert (out / name).stat().st_size > 10_000
    assert "correct poses" in capsys.readouterr().out


def test_bench_rejects_bad_arguments(capsys):
    assert main(["bench", "paper", "wang-zhao", "--trials", "0"]) == 2
    assert main(["bench", "paper", "wang-zhao", "--methods", "nope"]) == 2


def test_bench_chen_chang_quick(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    out = tmp_path / "cc"
    assert main(["bench", "paper", "chen-chang", "--trials", "1", "--out", str(out), "--no-peers"]) == 0
    report = json.loads((out / "results.json").read_text())
    assert {c["experiment"] for c in report["cells"]} == {"rotation", "k", "noise"}
    noise = next(c for c in report["cells"] if c["experiment"] == "noise")
    assert {"auto", "chen-chang", "angular-from-truth"} <= set(noise["methods"])
    for name in ("fig5_rotation.png", "fig6_7c_k.png", "fig7_noise.png"):
        assert (out / name).stat().st_size > 10_000
    assert "success rate" in capsys.readouterr().out


def test_bench_speed_smoke(tmp_path):
    pytest.importorskip("matplotlib")
    from resect.bench import speed
    from resect.cli import build_parser

    report = speed.run(out_dir=tmp_path, progress=False, smoke=True)
    saved = json.loads((tmp_path / "results.json").read_text())
    assert [row["n"] for row in saved["pnp"]] == list(speed.PNP_NS)
    for row in saved["pnp"]:
        assert row["times_us"]["resect-auto"] > 0 and row["mean_att_deg"]["resect-auto"] < 5.0
    assert saved["p3p"]["times_us"]["resect-p3p"] > 0
    assert saved["ransac"]["recall"]["resect-ransac"] > 0.95
    assert saved["gpnp"]["mean_att_deg"]["resect-gpnp-auto"] < 5.0
    assert set(saved["scaling"]["us_per_point"]) == {"10", "100"}
    assert (tmp_path / "speed.png").stat().st_size > 10_000
    text = speed.table(report)
    assert "solve_pnp auto" in text and "ransac" in text and "target" in text
    args = build_parser().parse_args(["bench", "speed", "--quick", "--out", str(tmp_path)])
    assert args.quick and args.func.__name__ == "_cmd_bench_speed"
