"""`workbench plan`, `derive`, `bench` from the command line; every bad input exits 2 with one line."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from workbench.cli import main

GOOD = ["plan", "--follower", "0,0,0", "--leader", "10,3,0", "--leader-velocity", "4,0,0"]


def run(args: list[str]) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "workbench.cli", *args], capture_output=True, text=True, timeout=120)


def test_plan_json_has_the_documented_keys() -> None:
    proc = run(GOOD + ["--json"])
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    for key in ("t_i", "t_f", "cost", "snap_l2", "peak_speed", "peak_accel", "peak_tilt_deg", "feasible", "status",
                "paper"):
        assert key in out
    assert out["status"] == "ok" and out["t_f"] > out["t_i"] > 0
    assert set(out["paper"]) == {"t_i", "t_f", "cost"} and out["paper"]["cost"] > out["cost"]


def test_plan_table_and_paper_error(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(GOOD + ["--rs", "3"]) == 0
    text = capsys.readouterr().out
    assert "t_f (docking)" in text and "no paper-literal solution" in text
    assert main(GOOD + ["--rs", "3", "--json"]) == 0
    assert "error" in json.loads(capsys.readouterr().out)["paper"]


def test_plan_approach_options(capsys: pytest.CaptureFixture[str]) -> None:
    results = {}
    for approach in ("los", "behind", "1,0,0"):
        assert main(GOOD + ["--approach", approach, "--json"]) == 0
        results[approach] = json.loads(capsys.readouterr().out)
    assert results["behind"] == results["1,0,0"]
    assert results["los"]["t_f"] != results["behind"]["t_f"]


@pytest.mark.parametrize(
    "extra, needle",
    [
        (["--follower", "0,0"], "--follower"),
        (["--follower", "a,b,c"], "--follower"),
        (["--leader", "1,2,nan"], "--leader"),
        (["--leader-velocity", "1,2,3,4"], "--leader-velocity"),
        (["--w1", "0"], "--w1"),
        (["--w2", "-1"], "--w2"),
        (["--rs", "nan"], "--rs"),
        (["--q", "inf"], "--q"),
        (["--q", "x"], "--q"),
        (["--approach", "0,0,0"], "--approach"),
        (["--approach", "up"], "--approach"),
    ],
)
def test_plan_bad_input_exits_2_with_one_line(extra: list[str], needle: str,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(GOOD + extra)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and needle in err and "Traceback" not in err


def test_plan_missing_argument_subprocess() -> None:
    proc = run(["plan", "--follower", "0,0,0"])
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1 and "--leader" in proc.stderr


def test_no_subcommand_prints_help(capsys: pytest.CaptureFixture[str]) -> None:
    assert main([]) == 0
    assert "plan" in capsys.readouterr().out


def test_bench_planner_json_smoke() -> None:
    proc = run(["bench", "--only", "planner", "--quick", "--json"])
    assert proc.returncode == 0, proc.stderr
    figures = json.loads(proc.stdout)["planner_hyp_per_s"]
    assert set(figures) == {"1000", "100000", "1000000"} and all(v > 0 for v in figures.values())


def test_bench_unknown_section() -> None:
    proc = run(["bench", "--only", "nosuch"])
    assert proc.returncode == 2 and "nosuch" in proc.stderr


@pytest.mark.slow  # the whole sympy derivation in a subprocess
def test_derive_prints_the_derivation() -> None:
    proc = run(["derive"])
    assert proc.returncode == 0, proc.stderr
    text = proc.stdout
    for needle in ("Euler-Lagrange", "Hamiltonian", "transversality", "t_i"):
        assert needle.lower() in text.lower()


def test_bench_profile_reports_every_stage_share(capsys: pytest.CaptureFixture[str]) -> None:
    from workbench.mission.profiling import STAGES

    assert main(["bench", "--profile", "--quick", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"order1", "order3"}
    for r in out.values():
        assert r["missions"] == 32 and r["batch_s"] > 0 and r["batch_cpu_s"] > 0
        for key in ("share", "cpu_share"):
            assert list(r[key]) == list(STAGES)
            assert abs(sum(r[key].values()) - 1.0) < 1e-9
            assert all(v >= 0.0 for v in r[key].values())
        assert r["share"]["flight kernel"] > 0 and r["share"]["planning"] > 0
    assert main(["bench", "--profile", "--quick"]) == 0
    table = capsys.readouterr().out
    assert "order1: 32 missions" in table and "order3: 32 missions" in table
    assert all(stage in table for stage in STAGES)
