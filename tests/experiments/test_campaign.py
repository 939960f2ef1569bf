"""Campaigns of episodes: the summary table, and resuming without re-running finished episodes."""

from __future__ import annotations

import json

import pytest

from cluttersearch.agent import AgentConfig
from cluttersearch.cli import main
from cluttersearch.experiments.campaign import markdown, summarize
from cluttersearch.mapping.belief import SensorModel


def _record(agent, scene, seed, success, actions, failure=None):
    return {"agent": agent, "scene": scene, "seed": seed, "success": success,
            "actions": actions, "failure": failure}


def test_summary_counts_successes_and_keeps_every_seed():
    records = [_record("baseline", "A", 0, True, 2), _record("baseline", "A", 1, True, 4),
               _record("baseline", "A", 2, False, 9, "no feasible action: none")]
    cell = summarize(records)["baseline"]["A"]
    assert cell["n"] == 3 and cell["successes"] == 2 and cell["mean_actions"] == 3.0
    assert cell["seeds"]["2"].startswith("F (no feasible action")
    assert "| A | 2/3, 3.0 (2, 4, F) |" in markdown(summarize(records))


def test_experiment_runs_once_and_resumes(tmp_path, capsys):
    out = tmp_path / "exp"
    args = ["experiment", "--agents", "baseline", "--scenes", "C1", "--seeds", "1",
            "--out", str(out)]
    assert main(args) == 0
    episode = out / "baseline" / "C1" / "seed0" / "episode.json"
    record = json.loads(episode.read_text())
    summary = json.loads((out / "summary.json").read_text())["summary"]
    assert summary["baseline"]["C1"]["n"] == 1
    assert summary["baseline"]["C1"]["successes"] == int(record["success"])
    stamp = episode.stat().st_mtime_ns
    capsys.readouterr()
    assert main(args) == 0  # finished episodes are read back, not run again
    assert "1 episodes already done, 0 to run" in capsys.readouterr().out
    assert episode.stat().st_mtime_ns == stamp


def test_experiment_rejects_an_unknown_agent(tmp_path, capsys):
    assert main(["experiment", "--agents", "memoryless", "--scenes", "C1", "--out",
                 str(tmp_path)]) == 2
    assert "unknown agent 'memoryless'" in capsys.readouterr().err


def test_experiment_rejects_a_corrupt_weights_file(tmp_path, capsys):
    weights = tmp_path / "broken.onnx"
    weights.write_bytes(b"not an onnx model" * 10)
    assert main(["experiment", "--agents", "completion", "--scenes", "C1", "--out",
                 str(tmp_path / "out"), "--completion-model", str(weights)]) == 2
    err = capsys.readouterr().err
    assert "broken.onnx: not a loadable ONNX completion model" in err
    assert not (tmp_path / "out" / "completion").exists()


def test_an_episode_that_raises_is_a_failure_and_the_campaign_goes_on(tmp_path, monkeypatch):
    from cluttersearch.experiments import campaign

    def broken(job):
        if job.seed == 0:
            raise RuntimeError("mesh went missing")
        return {**_record(job.agent, job.scene_name, job.seed, True, 2), "wall_time_s": 1.0}

    monkeypatch.setattr(campaign, "run_job", broken)
    summary = campaign.run_campaign(["baseline"], ["C1"], [0, 1], tmp_path, progress=lambda m: 0)
    cell = summary["baseline"]["C1"]
    assert cell["n"] == 2 and cell["successes"] == 1
    assert cell["seeds"]["0"] == "F (crashed: RuntimeError: mesh went missing)"
    assert (tmp_path / "summary.md").exists()


def test_completion_episodes_are_rerun_for_other_weights_threshold_or_rays(tmp_path, monkeypatch):
    from cluttersearch.digest import file_sha256
    from cluttersearch.experiments import campaign

    ran = []

    def fake_episode(job):  # records and stores an episode as run_episode does
        ran.append((job.config.completion_model, job.config.completion_threshold))
        record = {**job.expected,  # what the episode loop records; the keys under test below
                  **_record(job.agent, job.scene_name, job.seed, True, 2), "wall_time_s": 1.0,
                  "segmenter": job.config.segmenter,
                  "completion_model": job.config.completion_model,
                  "completion_model_sha256": file_sha256(job.config.completion_model),
                  "completion_threshold": job.config.completion_threshold,
                  "uses_simulator_truth": False, "pick_place_non_targets": False,
                  "rays": job.config.sensor.rays}
        job.out_dir.mkdir(parents=True, exist_ok=True)
        (job.out_dir / "episode.json").write_text(json.dumps(record))
        return record

    monkeypatch.setattr(campaign, "run_job", fake_episode)
    quiet = {"progress": lambda m: 0}
    campaign.run_campaign(["completion"], ["C1"], [0], tmp_path, **quiet)
    campaign.run_campaign(["completion"], ["C1"], [0], tmp_path, **quiet)
    assert len(ran) == 1  # same weights and threshold: read back
    campaign.run_campaign(["completion"], ["C1"], [0], tmp_path,
                          AgentConfig(completion_threshold=0.9), **quiet)
    assert len(ran) == 2 and ran[-1][1] == 0.9
    from cluttersearch.completion import WEIGHTS_DIR

    other = tmp_path / "other.onnx"  # other (real) weights: the campaign loads them first
    other.write_bytes((WEIGHTS_DIR / "d_free_clutter.onnx").read_bytes())
    campaign.run_campaign(["completion"], ["C1"], [0], tmp_path,
                          AgentConfig(completion_model=str(other), completion_threshold=0.9),
                          **quiet)
    assert len(ran) == 3 and ran[-1][0] == str(other)
    campaign.run_campaign(["completion"], ["C1"], [0], tmp_path,
                          AgentConfig(completion_model=str(other), completion_threshold=0.9,
                                      sensor=SensorModel(rays="per-voxel")), **quiet)
    assert len(ran) == 4  # the other ray mode: another belief, run again
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["completion_threshold"] == 0.9


def test_progress_counts_done_and_successes_and_estimates_the_time_left():
    from cluttersearch.experiments.campaign import Progress

    now = [0.0]
    tally = Progress(4, clock=lambda: now[0])
    now[0] = 30.0
    assert tally.add(_record("baseline", "A", 0, True, 2)) == (
        "1/4 done, 1 successes, about 1 min 30 s left")
    now[0] = 60.0
    assert tally.add(_record("baseline", "A", 1, False, 9)) == (
        "2/4 done, 1 successes, about 1 min 00 s left")
    now[0] = 4000.0
    tally.add(_record("baseline", "A", 2, True, 2))
    assert tally.add(_record("baseline", "A", 3, True, 2)).endswith("3 successes, about 0 s left")


def test_a_campaign_killed_and_started_again_loses_and_duplicates_nothing(tmp_path):
    """kill -9 of a real campaign's driver while an episode runs; the rerun keeps the
    finished episode, reruns the unfinished one, and counts each once."""
    import os
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "out"
    args = [sys.executable, "-m", "cluttersearch.cli", "experiment", "--agents", "baseline",
            "--scenes", "C1", "--seeds", "2", "--workers", "1", "--out", str(out)]
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    first = out / "baseline" / "C1" / "seed0" / "episode.json"
    second = out / "baseline" / "C1" / "seed1" / "episode.json"
    driver = subprocess.Popen(args, env=env, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline:  # until seed 0 is done and seed 1 is under way
            if first.exists() and "wall_time_s" in json.loads(first.read_text() or "{}") \
                    and second.exists():
                break
            time.sleep(0.05)
        else:
            pytest.fail("the campaign did not get to its second episode")
        os.killpg(driver.pid, signal.SIGKILL)
        driver.wait(timeout=30)
    finally:
        if driver.poll() is None:
            os.killpg(driver.pid, signal.SIGKILL)
    record = json.loads(second.read_text())  # whatever was on disk is whole JSON
    assert "wall_time_s" not in record  # an unfinished episode, not counted
    stamp = first.stat().st_mtime_ns
    rerun = subprocess.run(args, env=env, capture_output=True, text=True, timeout=600)
    assert rerun.returncode == 0, rerun.stderr[-2000:]
    assert "1 episodes already done, 1 to run" in rerun.stdout
    assert first.stat().st_mtime_ns == stamp
    summary = json.loads((out / "summary.json").read_text())["summary"]["baseline"]["C1"]
    assert summary["n"] == 2 and sorted(summary["seeds"]) == ["0", "1"]
    assert not list(out.rglob("*.tmp"))


TIMING_KEYS = {"wall_time_s", "loop_wall_time_s"}


def _without_timings(record):
    out = {k: v for k, v in record.items() if k not in TIMING_KEYS}
    out["steps"] = [{k: v for k, v in step.items() if k != "timing_s"}
                    for step in record["steps"]]
    return out


@pytest.mark.xdist_group("ray")  # one Ray test at a time: the kill test kills a Ray worker
def test_ray_and_the_local_pool_write_the_same_episode_records(tmp_path):
    pytest.importorskip("ray", reason="the Ray backend needs pip install "
                        "'cluttersearch[distributed]'")
    from cluttersearch.experiments import campaign

    quiet = {"progress": lambda m: 0}
    campaign.run_campaign(["baseline"], ["C1"], [0, 1], tmp_path / "local", workers=2, **quiet)
    campaign.run_campaign(["baseline"], ["C1"], [0, 1], tmp_path / "ray", workers=2,
                          backend="ray", **quiet)
    for seed in (0, 1):
        local, ray_ = (json.loads((tmp_path / b / "baseline" / "C1" / f"seed{seed}" /
                                   "episode.json").read_text()) for b in ("local", "ray"))
        assert local["steps"] and _without_timings(local) == _without_timings(ray_)
    assert (json.loads((tmp_path / "ray" / "summary.json").read_text())["summary"] ==
            json.loads((tmp_path / "local" / "summary.json").read_text())["summary"])


def test_an_unknown_backend_is_refused(tmp_path):
    from cluttersearch.experiments import campaign

    with pytest.raises(ValueError, match="backend 'dask'"):
        campaign.run_campaign(["baseline"], ["C1"], [0], tmp_path, backend="dask")


def test_a_killed_worker_loses_nothing_and_its_episodes_are_not_counted(tmp_path):
    """kill -9 of one worker of a real two-worker campaign: the finished episodes stay, the
    ones in flight are not counted, and the same command finishes them."""
    import os
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    out = tmp_path / "out"
    args = [sys.executable, "-m", "cluttersearch.cli", "experiment", "--agents", "baseline",
            "--scenes", "C1", "--seeds", "4", "--workers", "2", "--out", str(out)]
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    driver = subprocess.Popen(args, env=env, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                              text=True)
    episodes = out / "baseline" / "C1"
    deadline = time.monotonic() + 300
    killed = False
    while time.monotonic() < deadline and not killed:
        started = list(episodes.glob("seed*/episode.json")) if episodes.exists() else []
        running = [p for p in started if "wall_time_s" not in json.loads(p.read_text())]
        if running:
            children = subprocess.run(["pgrep", "-P", str(driver.pid)], capture_output=True,
                                      text=True).stdout.split()
            workers = [int(c) for c in children
                       if "spawn_main" in Path(f"/proc/{c}/cmdline").read_text(errors="ignore")]
            if workers:
                os.kill(workers[0], signal.SIGKILL)
                killed = True
        time.sleep(0.05)
    assert killed, "no worker was found mid-episode"
    stdout, _ = driver.communicate(timeout=300)
    assert "did not finish (a worker died)" in stdout
    finished = {p.parent.name for p in episodes.glob("seed*/episode.json")
                if "wall_time_s" in json.loads(p.read_text())}
    summary = json.loads((out / "summary.json").read_text())["summary"]
    counted = summary.get("baseline", {}).get("C1", {"n": 0, "seeds": {}})
    assert counted["n"] == len(finished) < 4  # in-flight episodes died with the pool
    assert not any(str(v).startswith("F (crashed") for v in counted["seeds"].values())
    rerun = subprocess.run(args, env=env, capture_output=True, text=True, timeout=600)
    assert f"{len(finished)} episodes already done, {4 - len(finished)} to run" in rerun.stdout
    summary = json.loads((out / "summary.json").read_text())["summary"]["baseline"]["C1"]
    assert summary["n"] == 4


@pytest.mark.xdist_group("ray")
def test_a_killed_ray_worker_loses_nothing_and_its_episode_is_not_counted(tmp_path):
    """kill -9 of the Ray worker running an episode of a real campaign on the Ray backend:
    the finished episodes stay, the killed one is not counted (Ray does not retry it), and the
    same command finishes it."""
    pytest.importorskip("ray", reason="the Ray backend needs pip install "
                        "'cluttersearch[distributed]'")
    import os
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    out = tmp_path / "out"
    args = [sys.executable, "-m", "cluttersearch.cli", "experiment", "--agents", "baseline",
            "--scenes", "C1", "--seeds", "3", "--workers", "1", "--backend", "ray",
            "--out", str(out)]
    token = f"CLUTTERSEARCH_TEST_RUN={os.getpid()}-{time.monotonic_ns()}"
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"),
           "CLUTTERSEARCH_TEST_RUN": token.split("=", 1)[1]}
    driver = subprocess.Popen(args, env=env, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                              text=True, start_new_session=True)
    episodes = out / "baseline" / "C1"
    deadline = time.monotonic() + 300
    killed = False
    try:
        while time.monotonic() < deadline and not killed:
            started = list(episodes.glob("seed*/episode.json")) if episodes.exists() else []
            if any("wall_time_s" not in json.loads(p.read_text() or "{}") for p in started):
                for proc in Path("/proc").glob("[0-9]*"):
                    try:
                        title = (proc / "cmdline").read_text(errors="ignore")
                        environ = (proc / "environ").read_bytes()
                    except OSError:
                        continue
                    # the worker running an episode of this test's campaign (its environment
                    # carries the token), not another Ray user's on the machine
                    if title.startswith("ray::run_job") and token.encode() in environ:
                        os.kill(int(proc.name), signal.SIGKILL)
                        killed = True
                        break
            time.sleep(0.05)
        assert killed, "no Ray worker was found mid-episode"
        stdout, _ = driver.communicate(timeout=300)
    finally:
        if driver.poll() is None:
            os.killpg(driver.pid, signal.SIGKILL)
    assert "did not finish (a worker died)" in stdout
    finished = {p.parent.name for p in episodes.glob("seed*/episode.json")
                if "wall_time_s" in json.loads(p.read_text())}
    counted = json.loads((out / "summary.json").read_text())["summary"].get(
        "baseline", {}).get("C1", {"n": 0, "seeds": {}})
    assert counted["n"] == len(finished) < 3
    assert not any(str(v).startswith("F (crashed") for v in counted["seeds"].values())
    rerun = subprocess.run(args, env=env, capture_output=True, text=True, timeout=600)
    assert f"{len(finished)} episodes already done, {3 - len(finished)} to run" in rerun.stdout
    assert json.loads((out / "summary.json").read_text())["summary"]["baseline"]["C1"]["n"] == 3


def test_a_record_from_before_the_ray_mode_was_recorded_counts_as_one_ray_per_point():
    from cluttersearch.experiments.campaign import _recorded

    assert _recorded({"agent": "baseline"}, "rays") == "per-point"
    assert _recorded({"rays": "per-voxel"}, "rays") == "per-voxel"


@pytest.mark.parametrize("agents, scenes, seeds, words", [
    (["baseline"], ["C1", "C1"], [0], "scene 'C1' given more than once"),
    (["baseline", "baseline"], ["C1"], [0], "agent given more than once: baseline"),
    (["baseline"], ["C1"], [0, 0], "seed given more than once: 0"),
])
def test_duplicates_are_refused_before_any_episode(tmp_path, agents, scenes, seeds, words):
    from cluttersearch.experiments.campaign import CampaignError, run_campaign

    with pytest.raises(CampaignError, match=words):
        run_campaign(agents, scenes, seeds, tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_two_scene_files_of_one_name_are_refused(tmp_path, capsys):
    from cluttersearch.world.scene import builtin_scene_dir

    copy = tmp_path / "copy.toml"
    copy.write_text((builtin_scene_dir() / "C1.toml").read_text())
    assert main(["experiment", "--scenes", "C1", str(copy), "--out", str(tmp_path / "o")]) == 2
    assert "are both named 'C1'" in capsys.readouterr().err


def test_pool_workers_start_with_one_thread_per_library(monkeypatch):
    """Each worker gets one thread per pool unless the user chose; the environment is as
    before afterwards."""
    import os

    from cluttersearch.experiments.campaign import WORKER_THREADS, one_thread_per_worker

    for name in WORKER_THREADS:
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setenv("OMP_NUM_THREADS", "3")
    with one_thread_per_worker():
        assert os.environ["OMP_NUM_THREADS"] == "3"
        assert all(os.environ[name] == "1" for name in WORKER_THREADS if name != "OMP_NUM_THREADS")
    assert os.environ["OMP_NUM_THREADS"] == "3"
    assert not any(name in os.environ for name in WORKER_THREADS if name != "OMP_NUM_THREADS")


def test_a_record_is_reused_wherever_the_checkout_lay_and_only_for_the_same_weights(tmp_path):
    from cluttersearch.agent import AgentConfig, check_agent_name, describe
    from cluttersearch.experiments.campaign import EpisodeJob, _finished

    config = AgentConfig()
    expected = describe(check_agent_name("completion"), config)
    assert expected["completion_model"] == "shipped:f_free_scenes.onnx"
    job = EpisodeJob("completion", "C1", "C1", 0, tmp_path, config, expected)
    path = tmp_path / "episode.json"

    def write(**changes):
        record = {**expected, "scene": "C1", "seed": 0, "success": False, "actions": 0,
                  "failure": "move limit reached (0 actions)", "steps": [],
                  "wall_time_s": 1.0, **changes}
        path.write_text(json.dumps(record))

    # a record made in another checkout (before 0.7.0 records named the model by its path)
    write(completion_model="/elsewhere/src/cluttersearch/completion/weights/"
                           "f_free_scenes.onnx")
    assert _finished(path, job) is not None
    write(completion_model_sha256="0" * 64)  # other weights: run again
    assert _finished(path, job) is None


def test_an_agent_without_the_network_is_reused_whatever_network_is_named(tmp_path):
    """completion_model is compared only for the agents that complete with it."""
    from cluttersearch.agent import AgentConfig, check_agent_name, describe
    from cluttersearch.completion import AGENT_MODEL
    from cluttersearch.config import with_settings
    from cluttersearch.experiments.campaign import EpisodeJob, _finished

    other = str(AGENT_MODEL.parent / "c_free_occluded.onnx")
    for agent, reused in (("baseline", True), ("memory", True), ("completion", False)):
        made_with = with_settings(AgentConfig(), {"completion_model": other}, "test")
        path = tmp_path / agent / "episode.json"
        path.parent.mkdir()
        path.write_text(json.dumps({**describe(check_agent_name(agent), made_with),
                                    "scene": "A", "seed": 0, "success": True, "actions": 1,
                                    "failure": None, "steps": [], "wall_time_s": 1.0}))
        config = AgentConfig()
        job = EpisodeJob(agent, "A", "A", 0, path.parent, config,
                         describe(check_agent_name(agent), config))
        assert (_finished(path, job) is not None) == reused, agent


def test_a_record_written_before_a_setting_was_renamed_is_reused_under_its_new_name(tmp_path):
    from cluttersearch.agent import AgentConfig, check_agent_name, describe
    from cluttersearch.experiments.campaign import EpisodeJob, _finished

    config = AgentConfig()
    described = describe(check_agent_name("baseline"), config)
    path = tmp_path / "episode.json"
    old = json.loads(json.dumps(described))
    old["config"]["resolution"] = old["config"].pop("voxel_size")  # as before 0.11.0
    path.write_text(json.dumps({**old, "scene": "A", "seed": 0, "success": True, "actions": 1,
                                "failure": None, "steps": [], "wall_time_s": 1.0}))
    job = EpisodeJob("baseline", "A", "A", 0, tmp_path, config, described)
    assert _finished(path, job) is not None
    old["config"]["resolution"] = 0.02  # made with another voxel size: run again
    path.write_text(json.dumps({**old, "scene": "A", "seed": 0, "success": True, "actions": 1,
                                "failure": None, "steps": [], "wall_time_s": 1.0}))
    assert _finished(path, job) is None


def test_a_record_from_before_a_setting_existed_is_reused_only_for_that_settings_old_value(
        tmp_path):
    from cluttersearch.agent import AgentConfig, check_agent_name, describe
    from cluttersearch.config import with_settings
    from cluttersearch.experiments.campaign import CONFIG_ADDED, EpisodeJob, _finished

    path = tmp_path / "episode.json"
    made_with = with_settings(AgentConfig(), CONFIG_ADDED, "test")  # the old values
    old = describe(check_agent_name("baseline"), made_with)
    for key in CONFIG_ADDED:  # the record was written before the key existed
        *parents, name = key.split(".")
        node = old["config"]
        for part in parents:
            node = node[part]
        del node[name]
        if not node and parents:  # a section added with its first key
            del old["config"][parents[0]]
    path.write_text(json.dumps({**old, "scene": "A", "seed": 0, "success": True, "actions": 1,
                                "failure": None, "steps": [], "wall_time_s": 1.0}))
    # a value other than the old one, per key
    another = {"planner.target_clearance": "seen", "planner.shorten_pushes": True,
               "planner.start_clearance": "seen", "completion_obstacle_threshold": 0.95,
               "completion_max_depth": 0.1,
               "execution.free_speed_fraction": 0.8, "execution.stall_checks": "segment",
               "execution.fast_segments": "home", "planner.clear_margin": 0.05,
               "completed_shadow_patience": 3, "simulation.render_samples": 8,
               "simulation.noslip_iterations": 0, "simulation.first_settle": "sleep",
               "avoid_futile_pushes": True, "planner.push_side": "clearer",
               "planner.push_side_min_swept": 450, "planner.push_reveal_margin": 0.03,
               "planner.sweep_completed": True, "planner.seen_grasps": True,
               "planner.open_hand_paths": True, "planner.finger_blockers": True,
               "planner.closed_hand_paths": True, "planner.blockers_first": True}
    assert set(another) == set(CONFIG_ADDED)
    for key, before in CONFIG_ADDED.items():
        same = with_settings(AgentConfig(), CONFIG_ADDED, "test")
        assert another[key] != before
        job = EpisodeJob("baseline", "A", "A", 0, tmp_path, same,
                         describe(check_agent_name("baseline"), same))
        assert _finished(path, job) is not None, key
        changed = with_settings(same, {key: another[key]}, "test")
        job = EpisodeJob("baseline", "A", "A", 0, tmp_path, changed,
                         describe(check_agent_name("baseline"), changed))
        assert _finished(path, job) is None, key


def test_a_record_of_a_setting_s_earlier_form_is_not_reused(tmp_path):
    """seen_grasps changed its form in 0.17.0: a 0.16.0 record made with it is run again, a
    0.17.0 one is reused, and a 0.16.0 record made without it is reused."""
    from cluttersearch.agent import AgentConfig, check_agent_name, describe
    from cluttersearch.config import with_settings
    from cluttersearch.experiments.campaign import EpisodeJob, _finished

    path = tmp_path / "episode.json"
    for on in (True, False):
        config = with_settings(AgentConfig(), {"planner.seen_grasps": on}, "test")
        job = EpisodeJob("completion", "A", "A", 0, tmp_path, config,
                         describe(check_agent_name("completion"), config))
        for version, reused in (("0.16.0", not on), ("0.17.0", True), ("0.17.1", True)):
            path.write_text(json.dumps({**job.expected, "scene": "A", "seed": 0,
                                        "agent": "completion", "success": True, "actions": 1,
                                        "failure": None, "steps": [], "wall_time_s": 1.0,
                                        "version": version}))
            assert (_finished(path, job) is not None) == reused, (on, version)
