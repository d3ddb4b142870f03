"""Tests of bench.benchmarks.closed_loop (python -m bench.perf_closed; the numbers themselves
are for the closing note, not a test).

The wall times are scripted so that every reported field can be checked against a
value worked out by hand: best and median of the right runs, ratios the right way up.
"""

import types

import numpy as np

import bench.benchmarks.closed_loop as pc
from bench.benchmarks.closed_loop import callback_cost, closed_loop_benchmark
from bench.perf_closed import main
from bench.sim.config import RunConfig

# scripted wall times per controller, s: the warm-up first (it must not count), then 3 repeats
WALLS = {"none": [9.0, 1.0, 0.8, 1.2], "proposed": [9.0, 2.0, 1.8, 2.4]}
REPLAY = {"proposed": [1.5, 1.4, 1.7]}  # the same runs with the controller's commands replayed
CPUS = {"none": [8.0, 0.9, 0.7, 1.0], "proposed": [8.0, 1.5, 1.6, 1.4]}  # CPU s of the runs


def test_benchmark_reports_best_median_and_ratios(monkeypatch):
    real, runs, seen = pc._timed_run, {}, {c: 0 for c in WALLS}
    replayed = {"proposed": 0}

    def scripted(config, replay=None, record=None):  # the physics: run once per controller
        c = config.controller
        if c not in runs:
            runs[c] = real(config, record=record)[1:4]
        if replay is not None:  # the recorded commands replayed without the controller
            assert replay, "the warm-up records the commands"
            wall = REPLAY[c][replayed[c]]
            replayed[c] += 1
            return (wall, *runs[c], wall)
        wall, cpu = WALLS[c][seen[c]], CPUS[c][seen[c]]
        seen[c] += 1
        return (wall, *runs[c], cpu)

    monkeypatch.setattr(pc, "_timed_run", scripted)
    monkeypatch.setattr(pc, "bare_step_time", lambda plant, steps: 0.4)
    res = closed_loop_benchmark(("none", "proposed"), repeats=3, duration_s=0.5)
    assert seen == {"none": 4, "proposed": 4} and replayed == {"proposed": 3}
    assert set(res["runs"]) == {"none", "proposed"}
    assert res["physics_steps"] == 500  # 0.5 s at the plant's 1 ms timestep
    assert res["bare_mj_step_s"] == 0.4
    none, prop = res["runs"]["none"], res["runs"]["proposed"]
    assert none["wall_runs_s"] == [1.0, 0.8, 1.2] and prop["wall_runs_s"] == [2.0, 1.8, 2.4]
    # by hand: best 0.8 and 1.8, medians 1.0 and 2.0; 0.5 s simulated
    np.testing.assert_allclose(
        [none["wall_s"], none["wall_median_s"], prop["wall_s"], prop["wall_median_s"]],
        [0.8, 1.0, 1.8, 2.0],
        rtol=1e-12,
    )
    np.testing.assert_allclose(
        [none["real_time_factor"], prop["real_time_factor"]], [0.5 / 0.8, 0.5 / 1.8], rtol=1e-9
    )
    np.testing.assert_allclose([none["ratio_to_none"], prop["ratio_to_none"]], [1.0, 2.25])
    np.testing.assert_allclose(prop["ratio_to_none_median"], 2.0, rtol=1e-12)
    # repeat by repeat: 2.0 / 1.0, 1.8 / 0.8, 2.4 / 1.2 = 2.0, 2.25, 2.0: median 2.0; none 1.0
    np.testing.assert_allclose(prop["paired_ratio_to_none_median"], 2.0, rtol=1e-12)
    np.testing.assert_allclose(none["paired_ratio_to_none_median"], 1.0, rtol=1e-12)
    # CPU medians by hand: none 0.9 (of 0.9, 0.7, 1.0), proposed 1.5 (of 1.5, 1.6, 1.4)
    np.testing.assert_allclose([none["cpu_median_s"], prop["cpu_median_s"]], [0.9, 1.5])
    np.testing.assert_allclose(prop["cpu_ratio_to_none_median"], 1.5 / 0.9, rtol=1e-12)
    np.testing.assert_allclose(prop["ratio_to_bare_step"], 1.8 / 0.4, rtol=1e-12)
    assert none["callback_us"] == 0.0 and prop["callback_us"] > 0
    # by hand: replay median 1.5 s; the controller's share (2.0 - 1.5) / none's 1.0
    assert none["replay_median_s"] is None and prop["replay_median_s"] == 1.5
    np.testing.assert_allclose(prop["controller_cost"], 0.5, rtol=1e-12)
    assert not none["rolled_over"] and not prop["rolled_over"]  # 0.5 s: the fishhook barely began


def test_callback_cost_is_the_mean_over_the_calls(monkeypatch):
    cfg = RunConfig(scenario="fishhook", controller="proposed", duration_s=0.3)
    _, trace, _, _, _ = pc._timed_run(cfg)
    monkeypatch.setattr(pc, "time", types.SimpleNamespace(perf_counter=iter([5.0, 5.002]).__next__))
    np.testing.assert_allclose(callback_cost(cfg, trace, calls=100), 20e-6, rtol=1e-9)


def test_cli_prints_a_table(capsys):
    assert main(["--ctrl", "none", "--repeats", "1", "--duration-s", "0.3"]) == 0
    out = capsys.readouterr().out
    assert "x real time" in out and out.splitlines()[-1].startswith("none")
