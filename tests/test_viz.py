"""Views: the Rerun recording says what the env did, and the rgb_array frame puts things where they are."""

import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest
import rerun as rr
import yaml
from pettingzoo.test import render_test
from rerun.chunk import RrdReader

from marl_uav.baselines import make_baseline
from marl_uav.config import ConfigError
from marl_uav.envs import UAVNetworkEnv, env as aec_env
from marl_uav.experiment import evaluate as evaluate_cli
from marl_uav.experiment import train as train_cli
from marl_uav.viz import draw_frame, rerun_logger, shutdown, world_to_pixel
from marl_uav.viz.cli import RerunSink
from marl_uav.viz.rerun_logger import RerunLogger, RerunUnavailable, end_within, open_recording
from marl_uav.viz.scene import FULL_COLOR, RATE_CLASS_COLORS, rate_classes, uav_colors

CONFIGS = Path(__file__).resolve().parent.parent / "configs"
SMALL = {"num_uavs": 2, "num_devices": 12, "mobile_devices": 4, "area_width_m": 120.0, "area_height_m": 100.0,
         "start_box_m": (20.0, 80.0), "mission_s": 60.0}


def read_entities(path: Path) -> dict[str, pa.Table]:
    """The temporal data of every entity of a .rrd file as one arrow table, sorted by step."""
    batches: dict[str, list[pa.RecordBatch]] = {}
    for chunk in RrdReader(str(path)).stream().to_chunks():
        if chunk.is_static:
            continue
        batches.setdefault(chunk.entity_path, []).append(chunk.to_record_batch())
    tables = {}
    for entity, parts in batches.items():
        table = pa.concat_tables([pa.Table.from_batches([b]) for b in parts], promote_options="permissive")
        tables[entity] = table.sort_by("step") if "step" in table.column_names else table
    return tables


def by_step(table: pa.Table, column: str) -> dict[int, object]:
    return dict(zip(table.column("step").to_pylist(), table.column(column).to_pylist()))


@pytest.fixture(scope="module")
def logged(tmp_path_factory):
    """One V_MR episode on a small two-UAV map, saved to .rrd, with the env's state at every step."""
    path = tmp_path_factory.mktemp("rrd") / "episode.rrd"
    env = UAVNetworkEnv(SMALL)
    policy = make_baseline("vmr", env.config)
    logger = RerunLogger(open_recording(RerunSink("save", str(path)), env.config, "test"), env.config, flush_every=7)
    obs, infos = env.reset(seed=4)
    logger.reset(env, infos, episode=0)

    def snapshot():
        fill = env.buffers_packets / env.config.buffer_capacity_packets
        return env.uav_positions_m, fill, env.mission_time_s, env.device_positions_m[env.targets]

    truth = {0: snapshot()}
    hovers = []
    while env.agents:
        obs, _, _, _, infos = env.step(policy(obs))
        logger.step(env, infos)
        hovers += list(env.started_hovers.values())
        truth[len(truth)] = snapshot()
    logger.close()
    return path, env, truth, hovers


def test_recording_holds_the_env_uav_positions_at_every_step(logged):
    path, env, truth, _ = logged
    positions = by_step(read_entities(path)["/map/uavs"], "Points2D:positions")
    assert sorted(positions) == sorted(truth)
    for step in (0, 1, len(truth) // 2, len(truth) - 1):
        np.testing.assert_allclose(np.array(positions[step]), truth[step][0], atol=1e-4)


def test_coverage_discs_have_the_true_radii_around_each_uav(logged):
    path, env, truth, _ = logged
    entities = read_entities(path)
    for name, radius in (("dc", env.config.dc_radius_m), ("eh", env.config.eh_radius_m)):
        strips = by_step(entities[f"/map/coverage/{name}"], "LineStrips2D:strips")
        for step in (0, len(truth) - 1):
            circles = np.array(strips[step])  # (N, points, 2)
            assert circles.shape[0] == env.config.num_uavs
            distance = np.linalg.norm(circles - truth[step][0][:, None, :], axis=2)
            np.testing.assert_allclose(distance, radius, rtol=1e-5)


def test_buffer_bar_chart_has_one_value_per_device_equal_to_the_buffers(logged):
    path, env, truth, _ = logged
    bars = by_step(read_entities(path)["/buffers"], "BarChart:values")
    for step in (0, 3, len(truth) - 1):
        tensor = bars[step][0]
        assert tensor["shape"] == [env.config.num_devices]
        np.testing.assert_allclose(np.array(tensor["buffer"]), truth[step][1], rtol=1e-12)  # float64 values


def test_time_series_live_on_the_step_mission_time_and_episode_timelines(logged):
    path, env, truth, _ = logged
    entities = read_entities(path)
    for name in ("/reward/r_dc", "/reward/r_eh", "/reward/r_ec", "/reward/r_aux", "/reward/weighted", "/uav/served",
                 "/uav/power_w", "/uav/harvested_energy_uj", "/team/full_buffers", "/team/overflow"):
        table = entities[name]
        assert {"step", "mission_time", "episode"} <= set(table.column_names), name
        assert pa.types.is_duration(table.schema.field("mission_time").type), name
        assert table.num_rows == len(truth) - 1, name  # one row per step after reset
    table = entities["/uav/served"]
    nanoseconds = dict(zip(table.column("step").to_pylist(), table.column("mission_time").cast(pa.int64()).to_pylist()))
    last = max(nanoseconds)
    for step in (1, last // 2, last):
        assert nanoseconds[step] / 1e9 == pytest.approx(truth[step][2], abs=1e-9)
    served = by_step(entities["/uav/served"], "Scalars:scalars")[last]
    assert served == env.stats.per_uav["served"]
    assert entities["/episodes/served"].column("Scalars:scalars").to_pylist() == [[sum(served)]]


def event_lines(path: Path) -> list[str]:
    return [t[0] for t in read_entities(path)["/events"].column("TextLog:text").to_pylist()]


def test_events_log_every_hover_with_its_device_rate_and_duration(logged):
    path, env, _, hovers = logged
    lines = event_lines(path)
    starts = [t for t in lines if "hovers over device" in t]
    assert len(hovers) > 0 and len(starts) == len(hovers)
    for line, hover in zip(starts, hovers):
        assert f"device {hover.device} on channel {hover.channel}:" in line and f"{hover.rate_bps / 1e6:.3f} Mbit/s" in line
        assert f"for {hover.duration_s:.2f} s" in line and f"charging {len(hover.charged)} device(s)" in line
    ends = sum("ends its hover" in t for t in lines)
    unfinished = sum("the mission ends during" in t for t in lines)
    assert unfinished == int(env.busy.sum()) and ends + unfinished == len(hovers)


def test_map_shows_classes_markers_trails_and_targets(logged):
    path, env, truth, _ = logged
    entities = read_entities(path)
    last = len(truth) - 1
    classes = by_step(entities["/map/devices"], "Points2D:class_ids")
    assert classes[last] == rate_classes(env.arrival_rates_pps, env.config.arrival_rates_pps).tolist()
    mobile = by_step(entities["/map/devices/mobile"], "Points2D:positions")
    np.testing.assert_allclose(np.array(mobile[last]), env.device_positions_m[: env.config.mobile_devices], atol=1e-4)
    trails = by_step(entities["/map/trails"], "LineStrips2D:strips")
    assert [len(strip) for strip in trails[last]] == [last + 1] * env.config.num_uavs
    np.testing.assert_allclose(np.array([strip[-1] for strip in trails[last]]), truth[last][0], atol=1e-4)
    np.testing.assert_allclose(np.array([strip[0] for strip in trails[last]]), truth[0][0], atol=1e-4)
    targets = by_step(entities["/map/targets"], "LineStrips2D:strips")
    for step in (0, last // 2, last):
        np.testing.assert_allclose(np.array(targets[step])[:, 1], truth[step][3], atol=1e-4)


def test_the_recording_verifies(logged):
    path = logged[0]
    done = subprocess.run([sys.executable, "-m", "rerun", "rrd", "verify", str(path)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr


def test_recording_carries_the_default_layout_bounded_to_the_area(logged):
    path, env, _, _ = logged
    reader = RrdReader(str(path))
    (store,) = reader.blueprints()
    values: dict[str, list] = {}
    for chunk in reader.stream(store=store).to_chunks():
        batch = chunk.to_record_batch()
        for name in ("ViewBlueprint:class_identifier", "VisualBounds2D:range", "TimePanelBlueprint:timeline"):
            if name in batch.schema.names:
                values.setdefault(name, []).extend(v[0] for v in batch.column(name).to_pylist())
    views = values["ViewBlueprint:class_identifier"]
    assert views.count("2D") == 1 and views.count("BarChart") == 1 and views.count("TextLog") == 1
    assert views.count("TimeSeries") >= 9
    (bounds,) = values["VisualBounds2D:range"]
    assert bounds["x_range"][0] < 0 < env.config.area_width_m < bounds["x_range"][1] < 1.1 * env.config.area_width_m
    assert bounds["y_range"][0] < 0 < env.config.area_height_m < bounds["y_range"][1] < 1.1 * env.config.area_height_m
    assert values["TimePanelBlueprint:timeline"] == ["step"]


def test_one_uav_hovers_start_and_end_in_the_same_macro_step(tmp_path):
    env = UAVNetworkEnv({**SMALL, "num_uavs": 1})
    path = tmp_path / "one.rrd"
    logger = RerunLogger(open_recording(RerunSink("save", str(path)), env.config), env.config)
    policy = make_baseline("vmax", env.config)
    obs, infos = env.reset(seed=1)
    logger.reset(env, infos, episode=0)
    hovers = 0
    while env.agents:
        obs, _, _, _, infos = env.step(policy(obs))
        logger.step(env, infos)
        hovers += infos["uav_0"]["hover_device"] >= 0
    logger.close()
    lines = event_lines(path)
    assert hovers > 0 and sum("ends its hover" in t for t in lines) == hovers


def test_training_with_a_logger_learns_exactly_what_it_learns_without(tmp_path):
    config = tmp_path / "tiny.yaml"
    config.write_text(yaml.safe_dump({
        "extends": str(CONFIGS / "paper.yaml"),
        "env": {"num_devices": 8, "mobile_devices": 2, "mission_s": 40.0, "area_width_m": 100.0, "area_height_m": 100.0,
                "start_box_m": [20.0, 80.0]},
        "algo": {"buffer_size": 64, "batch_size": 16, "actor_hidden": [16], "actor_head": 16, "critic_hidden": [16]},
    }))
    recording = tmp_path / "train.rrd"
    argv = ["--config", str(config), "--episodes", "3", "--no-progress"]
    assert train_cli.main([*argv, "--out", str(tmp_path / "plain")]) == 0
    watched_argv = [*argv, "--out", str(tmp_path / "logged"), "--rerun", "save", str(recording), "--rerun-every", "2"]
    assert train_cli.main(watched_argv) == 0
    plain, watched = ((tmp_path / run / "metrics.csv").read_text().splitlines() for run in ("plain", "logged"))
    wall = train_cli.COLUMNS.index("wall_s")
    drop_wall = lambda lines: [[c for i, c in enumerate(line.split(",")) if i != wall] for line in lines]  # noqa: E731
    assert drop_wall(plain) == drop_wall(watched)
    episodes = read_entities(recording)["/map/uavs"].column("episode").to_pylist()
    assert sorted(set(episodes)) == [0, 2]  # every 2nd episode


def test_evaluate_logs_every_episode_and_rejects_a_bad_sink(tmp_path, capsys):
    recording = tmp_path / "eval.rrd"
    argv = ["--baseline", "vme", "--config", str(CONFIGS / "multi_uav.yaml"), "--episodes", "2", "--json"]
    assert evaluate_cli.main([*argv, "--rerun", "save", str(recording)]) == 0
    assert sorted(set(read_entities(recording)["/map/uavs"].column("episode").to_pylist())) == [0, 1]
    assert evaluate_cli.main([*argv, "--rerun", "save", "no-suffix"]) == 2
    assert "ending in .rrd" in capsys.readouterr().err


def test_train_rejects_rerun_every_zero(tmp_path, capsys):
    assert train_cli.main(["--episodes", "1", "--rerun-every", "0", "--out", str(tmp_path / "r")]) == 2
    assert "--rerun-every 0" in capsys.readouterr().err


def log_episodes(env, path: Path, policy, seeds, options=None) -> None:
    logger = RerunLogger(open_recording(RerunSink("save", str(path)), env.config), env.config)
    for episode, seed in enumerate(seeds):
        obs, infos = env.reset(seed=seed, options=options)
        logger.reset(env, infos, episode)
        while env.agents:
            obs, _, _, _, infos = env.step(policy(obs))
            logger.step(env, infos)
    logger.close()


def test_episodes_follow_each_other_on_the_step_timeline(tmp_path):
    env = UAVNetworkEnv({**SMALL, "mission_s": 15.0})
    path = tmp_path / "two.rrd"
    log_episodes(env, path, make_baseline("vmr", env.config), seeds=(1, 2))
    table = read_entities(path)["/map/uavs"]
    steps, episodes = table.column("step").to_pylist(), table.column("episode").to_pylist()
    assert len(set(steps)) == len(steps) and steps == sorted(steps)
    assert episodes == sorted(episodes) and set(episodes) == {0, 1}


def test_rejected_moves_near_collisions_and_unknown_rates_are_logged(tmp_path):
    env = UAVNetworkEnv(SMALL)
    path = tmp_path / "edge.rrd"
    west_and_still = lambda obs: {"uav_0": np.array([1.0, 1.0]), "uav_1": np.array([0.0, 0.0])}  # noqa: E731
    rates = [4.0] * 11 + [7.0]  # 7 packets/s is none of the config's classes
    log_episodes(env, path, west_and_still, seeds=(0,),
                 options={"uav_positions_m": [[5.0, 50.0], [7.0, 50.0]], "arrival_rates_pps": rates})
    lines = event_lines(path)
    steps = int(env.config.mission_s / env.config.slot_s)
    assert sum("uav_0 move rejected" in t for t in lines) == steps
    assert sum("safety distance" in t for t in lines) == 2 * steps  # counted for each UAV of the pair, as the env does
    classes = read_entities(path)["/map/devices"].column("Points2D:class_ids").to_pylist()[0]
    assert classes[-1] == len(set(env.config.arrival_rates_pps)) and classes[0] == 0  # the "other" legend entry


def test_step_before_reset_is_an_error():
    env = UAVNetworkEnv(SMALL)
    logger = RerunLogger(rr.RecordingStream("marl_uav_test"), env.config)
    with pytest.raises(RuntimeError, match="before reset"):
        logger.step(env, {})


@pytest.mark.parametrize("words, message", [
    ([], "must be one of"), (["show"], "must be one of"), (["spawn", "x"], "takes no argument"),
    (["save"], "ending in .rrd"), (["connect", "a", "b"], "at most one URL"),
    (["serve", "web"], "at most two ports"), (["serve", "1", "2", "3"], "at most two ports"),
    (["serve", "70000"], "at most two ports"), (["serve", "9000", "9000"], "two different ports"),
])
def test_bad_sinks_are_named(words, message):
    with pytest.raises(ConfigError, match=message):
        RerunSink.parse(words)


def test_sinks_parse():
    assert RerunSink.parse(["save", "a/b.rrd"]) == RerunSink("save", "a/b.rrd")
    assert RerunSink.parse(["connect"]) == RerunSink("connect", None)
    assert RerunSink.parse(["spawn"]) == RerunSink("spawn", None)
    assert RerunSink.parse(["serve"]).ports == (9090, 9876)
    assert RerunSink.parse(["serve", "8000"]).ports == (8000, 9876)
    assert RerunSink.parse(["serve", "8000", "8001"]).ports == (8000, 8001)


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


@pytest.fixture
def headless(monkeypatch):
    """A machine without a display, as CI and cluster nodes are."""
    for name in ("DISPLAY", "WAYLAND_DISPLAY", "WAYLAND_SOCKET"):
        monkeypatch.delenv(name, raising=False)


@pytest.mark.parametrize("words, why", [
    (["spawn"], "there is no display"),
    (["connect", "rerun+http://127.0.0.1:{port}/proxy"], "no Rerun viewer listens there"),
])
@pytest.mark.parametrize("cli", ["train", "evaluate"])
def test_a_sink_that_can_show_nothing_warns_once_and_the_run_finishes(tmp_path, capsys, headless, words, why, cli):
    words = [w.format(port=free_port()) for w in words]
    began = time.monotonic()
    with pytest.warns(RerunUnavailable, match=why) as caught:
        if cli == "train":
            argv = ["--config", str(CONFIGS / "multi_uav.yaml"), "--episodes", "1", "--set", "mission_s=20",
                    "--out", str(tmp_path / "run"), "--no-progress", "--rerun", *words]
            assert train_cli.main(argv) == 0
        else:
            assert evaluate_cli.main(["--baseline", "vmr", "--episodes", "1", "--json", "--rerun", *words]) == 0
    assert len([w for w in caught if w.category is RerunUnavailable]) == 1
    assert ('"last_episodes_mean"' if cli == "train" else '"team"') in capsys.readouterr().out  # results printed
    assert time.monotonic() - began < 30  # the connect probe waits 1 s; nothing blocks


def test_a_viewer_that_accepts_but_never_reads_does_not_hang_the_run():
    # A frozen viewer: the port accepts connections, nothing reads them. Ending the stream the usual way would
    # wait for ever (the logger abandons it instead).
    with socket.socket() as silent:
        silent.bind(("127.0.0.1", 0))
        silent.listen(16)
        url = f"rerun+http://127.0.0.1:{silent.getsockname()[1]}/proxy"
        began = time.monotonic()
        # Ten episodes of three UAVs fill Rerun's send buffer, past which its flush no longer keeps its timeout.
        done = subprocess.run([sys.executable, "-m", "marl_uav.evaluate", "--baseline", "vmr", "--uavs", "3",
                               "--episodes", "10", "--json", "--rerun", "connect", url],
                              capture_output=True, text=True, timeout=180)
    assert done.returncode == 0 and '"team"' in done.stdout
    assert "did not take the whole recording within 5 s" in done.stderr
    assert time.monotonic() - began < 60


def test_serve_keeps_serving_after_the_run_until_ctrl_c(tmp_path):
    import urllib.request

    web, grpc = free_port(), free_port()
    run = subprocess.Popen([sys.executable, "-m", "marl_uav.evaluate", "--baseline", "vmr", "--episodes", "1", "--json",
                            "--rerun", "serve", str(web), str(grpc)],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        for line in run.stderr:  # the run ends, says it still serves, and waits
            if "The run has ended; its recording is still served" in line:
                break
        else:
            pytest.fail(f"the run ended without serving on (status {run.wait()})")
        time.sleep(1.0)
        assert run.poll() is None
        with urllib.request.urlopen(f"http://127.0.0.1:{web}/", timeout=30) as page:  # opened after the run ended
            assert page.status == 200
        with socket.create_connection(("127.0.0.1", grpc), timeout=30):
            pass  # the recording's gRPC server too
        run.send_signal(signal.SIGINT)
        assert run.wait(timeout=180) == 0  # generous: a loaded machine's Rerun takes its time to shut down
        assert "stopped serving" in run.stderr.read() and '"team"' in run.stdout.read()  # its results were printed
    finally:
        if run.poll() is None:
            run.kill()


def test_serve_refuses_ports_in_use_before_the_run(capsys):
    with socket.socket() as taken:
        taken.bind(("", 0))
        taken.listen()
        port = taken.getsockname()[1]
        argv = ["--baseline", "vmr", "--episodes", "1", "--rerun", "serve", str(port), str(free_port())]
        assert evaluate_cli.main(argv) == 2
    assert f"port(s) [{port}] are in use" in capsys.readouterr().err


class _FrozenSink:
    """A recording whose flush never returns, as Rerun's does with a frozen viewer and a full send buffer."""

    def __init__(self) -> None:
        self.disconnected = False

    def flush(self, *, timeout_sec: float) -> None:
        time.sleep(3600)  # deaf to its timeout, on a daemon thread the test does not wait for

    def disconnect(self) -> None:
        self.disconnected = True


class _HealthySink(_FrozenSink):
    def flush(self, *, timeout_sec: float) -> None:
        pass


def test_ending_a_frozen_sink_gives_up_after_its_timeout_and_unregisters_rerun_exit_handler(monkeypatch):
    unregistered = []
    monkeypatch.setattr(rerun_logger.rr, "unregister_shutdown", lambda: unregistered.append(True))
    monkeypatch.setattr(rerun_logger, "ABANDONED", threading.Event())
    began = time.monotonic()
    assert end_within(_FrozenSink(), 0.5) is False
    assert time.monotonic() - began < 0.5 + 1.5 and unregistered == [True] and rerun_logger.ABANDONED.is_set()
    healthy = _HealthySink()
    assert end_within(healthy, 0.5) is True and healthy.disconnected and unregistered == [True]


def test_ctrl_c_while_ending_a_frozen_sink_abandons_it_and_goes_through(monkeypatch):
    unregistered = []
    monkeypatch.setattr(rerun_logger.rr, "unregister_shutdown", lambda: unregistered.append(True))
    monkeypatch.setattr(rerun_logger, "ABANDONED", threading.Event())

    class InterruptedJoin(threading.Thread):
        def join(self, timeout=None):
            raise KeyboardInterrupt  # Ctrl-C, as Python delivers it between two joins

    monkeypatch.setattr(rerun_logger.threading, "Thread", InterruptedJoin)
    with pytest.raises(KeyboardInterrupt):
        end_within(_FrozenSink(), 5.0)
    assert unregistered == [True]  # else Rerun's exit handler would wait for the frozen sink for ever


def test_a_command_exits_with_its_status_through_sys_exit_when_no_recording_was_abandoned(monkeypatch):
    monkeypatch.setattr(shutdown, "ABANDONED", threading.Event())
    with pytest.raises(SystemExit) as exited:
        shutdown.exit_process(2)
    assert exited.value.code == 2


def test_a_process_that_abandoned_a_recording_ends_at_once_with_its_status_and_its_output():
    # The abandoned thread sleeps for an hour; the process must not wait for it, must skip the shutdown it could
    # come back during (the exit handlers: this one prints), and must not lose what it printed to a buffered pipe.
    script = (
        "import atexit, time\n"
        "atexit.register(print, 'the shutdown ran')\n"
        "from marl_uav.viz.rerun_logger import end_within\nfrom marl_uav.viz.shutdown import exit_process\n"
        "class Frozen:\n"
        "    def flush(self, *, timeout_sec): time.sleep(3600)\n"
        "    def disconnect(self): pass\n"
        "assert end_within(Frozen(), 0.2) is False\n"
        "print('the results')\n"
        "exit_process(3)\n")
    began = time.monotonic()
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert done.returncode == 3 and done.stdout == "the results\n", done.stderr
    assert time.monotonic() - began < 60


def test_a_process_that_abandoned_a_recording_keeps_its_status_when_its_stdout_is_closed():
    # A reader gone (`evaluate ... | head`) makes the last flush fail; the status must still be the command's own.
    script = (
        "import sys, time\n"
        "from marl_uav.viz.rerun_logger import end_within\nfrom marl_uav.viz.shutdown import exit_process\n"
        "class Frozen:\n"
        "    def flush(self, *, timeout_sec): time.sleep(3600)\n"
        "    def disconnect(self): pass\n"
        "assert end_within(Frozen(), 0.2) is False\n"
        "sys.stdout.close()\n"
        "exit_process(3)\n")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert done.returncode == 3, done.stderr


def test_human_render_mode_without_a_display_warns_once_and_runs(headless):
    env = UAVNetworkEnv(SMALL, render_mode="human")
    with pytest.warns(RerunUnavailable, match="render_mode='human': there is no display") as caught:
        env.reset(seed=0)
        while env.agents:
            env.step({a: np.array([0.5, 0.0]) for a in env.agents})
        env.reset(seed=1)
    assert len(caught) == 1 and env.render() is None
    env.close()


def test_human_render_mode_logs_every_reset_and_step(tmp_path, monkeypatch):
    path = tmp_path / "human.rrd"

    def saving(sink, config, name=None, who=None):  # a viewer with a display, written to a file instead
        return open_recording(RerunSink("save", str(path)), config, name)

    monkeypatch.setattr(rerun_logger, "open_recording", saving)
    env = UAVNetworkEnv({**SMALL, "mission_s": 10.0}, render_mode="human")
    env.reset(seed=0)
    steps = 0
    while env.agents:
        env.step({a: np.array([0.5, 0.0]) for a in env.agents})
        steps += 1
    assert env.render() is None
    env.close()
    uavs = read_entities(path)["/map/uavs"]
    assert uavs.num_rows == 1 + steps and set(uavs.column("episode").to_pylist()) == {0}


# ---------------------------------------------------------------------- rgb_array
def pinned_env() -> UAVNetworkEnv:
    env = UAVNetworkEnv(SMALL, render_mode="rgb_array", render_size_px=256)
    devices = np.array([[10.0 + 9.0 * k, 90.0 - 6.0 * k] for k in range(12)])
    buffers = np.zeros(12)
    buffers[5] = env.config.buffer_capacity_packets  # one full buffer
    env.reset(seed=0, options={"uav_positions_m": [[30.0, 20.0], [100.0, 70.0]], "device_positions_m": devices,
                               "buffers_packets": buffers, "arrival_rates_pps": [4.0, 8.0, 15.0, 20.0] * 3})
    return env


def test_rgb_array_frame_puts_uavs_and_devices_at_their_pixels():
    env = pinned_env()
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.shape[1] == 256 and frame.shape[0] < 256  # 120 m x 100 m: wider than tall
    area = (env.config.area_width_m, env.config.area_height_m)
    for (col, row), color in zip(world_to_pixel(env.uav_positions_m, area, 256).round().astype(int), uav_colors(2)):
        assert (frame[row, col] == color).all()
    scene = env.scene()
    for j in (0, 1, 2, 7):  # static (0..3 are mobile: drawn as squares, same centre colour), empty buffers
        col, row = world_to_pixel(env.device_positions_m[j], area, 256).round().astype(int)
        assert (frame[row, col] == RATE_CLASS_COLORS[scene.rate_class[j]]).all(), j
    col, row = world_to_pixel(env.device_positions_m[5], area, 256).round().astype(int)
    radius = 2.0 + 3.0 + 2.0  # full buffer: disc of radius 5 px, red ring at 7 px
    assert (frame[row, col + int(radius)] == FULL_COLOR).all()
    col, row = world_to_pixel([area[0], area[1] / 2], area, 256).round().astype(int)
    assert col == 256 - 8 and (frame[row, col] < 255).all() and (frame[row, col + 1] == 255).all()  # right border


def test_rgb_array_frame_follows_the_uavs():
    env = pinned_env()
    before = env.render()
    env.step({a: np.array([1.0, 0.0]) for a in env.possible_agents})
    after = env.render()
    assert not np.array_equal(before, after)
    assert np.array_equal(after, draw_frame(env.scene(), 256))


def test_render_without_a_mode_warns_and_returns_none():
    env = UAVNetworkEnv(SMALL)
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert env.render() is None


@pytest.mark.filterwarnings("ignore::marl_uav.viz.rerun_logger.RerunUnavailable")  # human mode here has no display
def test_pettingzoo_render_test_passes_for_both_modes(headless):
    render_test(lambda render_mode=None: aec_env(SMALL, render_mode=render_mode))


def test_rate_classes_index_the_config_rates():
    classes = rate_classes(np.array([20.0, 4.0, 8.0, 7.0, 15.0]), (4.0, 8.0, 15.0, 20.0))
    assert classes.tolist() == [3, 0, 1, -1, 2]


def test_the_env_options_show_altitude_uplink_channels_and_candidate_scores(tmp_path):
    path = tmp_path / "options.rrd"
    env = UAVNetworkEnv({**SMALL, "flight": "3d", "association": "learned", "candidates_k": 3, "num_channels": 2,
                         "interference": "co_channel", "mobile_devices": 0})
    policy = make_baseline("vmr", env.config)
    logger = RerunLogger(open_recording(RerunSink("save", str(path)), env.config, "test"), env.config)
    obs, infos = env.reset(seed=4, options={"uav_altitudes_m": [10.0, 40.0]})
    logger.reset(env, infos, episode=0)
    channels, scores = {}, {}
    while env.agents:
        obs, _, _, _, infos = env.step(policy(obs))
        logger.step(env, infos)
        channels[logger._global_step] = [f"ch {c}" for c, b in zip(env.uplink_channels.tolist(), env.busy) if b]
        scores[logger._global_step] = env.candidate_scores.ravel()
    logger.close()
    entities = read_entities(path)
    altitude = by_step(entities["/uav/altitude_m"], "Scalars:scalars")
    assert altitude[1] == [10.0, 40.0]  # the straight line holds its altitude
    assert "uav_1 40 m" in by_step(entities["/map/uavs"], "Points2D:labels")[1][1]
    labels = by_step(entities["/map/uplinks"], "LineStrips2D:labels")
    shown = {step: value for step, value in labels.items() if value}
    assert shown and all(value == channels[step] for step, value in shown.items())
    candidates = by_step(entities["/map/candidates"], "Points2D:labels")
    step = max(candidates)
    assert candidates[step] == [f"{v:+.2f}" for v in scores[step]]
    assert any("on channel 1" in line for line in event_lines(path))  # uav_1 uses channel 1 (fixed: i mod C)


def test_batteries_show_bases_battery_bars_and_timelines_landings_losses_and_ages(tmp_path):
    from marl_uav.baselines import ReturnHome

    path = tmp_path / "missions.rrd"
    # uav_0 flies home by the return rule and lands; uav_1 stands still away from the base until it is lost.
    env = UAVNetworkEnv({**SMALL, "battery_j": 1500.0, "ages": True, "bases_m": [[60.0, 50.0]], "mobile_devices": 0})
    home = ReturnHome(make_baseline("vmr", env.config), env.config)
    policy = lambda obs: {**home(obs), "uav_1": np.array([0.0, 0.0])}  # noqa: E731
    log_episodes(env, path, policy, seeds=(0,), options={"uav_positions_m": [[40.0, 50.0], [100.0, 90.0]]})
    entities = read_entities(path)
    battery = by_step(entities["/uav/battery"], "Scalars:scalars")
    bars = entities["/batteries"]
    assert len(bars) == len(battery) + 1  # the bars from the reset on, the series from the first step
    assert 1.0 in [fractions[0] for fractions in battery.values()][2:]  # uav_0 recharged
    assert battery[max(battery)][1] == 0.0  # uav_1 emptied
    labels = by_step(entities["/map/uavs"], "Points2D:labels")
    assert any("uav_1 lost" in step for step in labels.values())
    assert any("uav_0 landed" in label for step in labels.values() for label in step)
    lines = event_lines(path)
    assert any("uav_0 lands on a base" in t for t in lines) and any("uav_0 takes off" in t for t in lines)
    assert sum("uav_1 is lost" in t for t in lines) == 1
    ages = by_step(entities["/ages"], "BarChart:values")
    assert len(ages) == len(bars) and "/team/mean_age_s" in entities
    static = {chunk.entity_path for chunk in RrdReader(str(path)).stream().to_chunks() if chunk.is_static}
    assert "/map/bases" in static
