"""Outputs as sinks (issue 37): the service and replay take one list of sinks (on_scan,
on_event, close, whether the sink wants predicted paths); JSON lines, the log, the event
file, the dashboard and the operator's MAVLink output are sinks."""

from pathlib import Path

import pytest

from daemon import cli


@pytest.mark.slow
@pytest.mark.parametrize("command", ["demo", "run"])
def test_the_dashboard_gets_the_models_predicted_paths_in_every_scan(monkeypatch, tmp_path,
                                                                     command):
    """The dashboard was attached after the Service was built, which had fixed the scans to
    carry no predicted paths: the plan view drew constant velocity's straight segments, not
    the paths the default model warns on.

    The link locks on a drone at its third heartbeat (1 Hz), so positions come about 3 s
    after the players start: 12 s leave room for a loaded machine (6 s once did not, in CI
    beside SITL flights)."""
    from daemon import dashboard
    from daemon.offline import demo

    seen = []
    monkeypatch.setattr(cli, "_dashboard_wanted", lambda args: True)
    monkeypatch.setattr(dashboard.Dashboard, "__enter__", lambda self: self)
    monkeypatch.setattr(dashboard.Dashboard, "__exit__", lambda self, *exc: False)
    monkeypatch.setattr(dashboard.DashboardState, "update",
                        lambda self, result, links=(): seen.append(result))
    if command == "demo":
        code = cli.main(["demo", "--duration", "12"])
    else:  # uav-stca run on the demo's two players
        ports = [demo.free_udp_port(), demo.free_udp_port()]
        config = tmp_path / "site.toml"
        config.write_text("".join(f'[[drones]]\nname = "drone{i + 1}"\n'
                                  f'url = "udpin:127.0.0.1:{p}"\n' for i, p in enumerate(ports)))
        vehicles = demo.players(ports)
        for v in vehicles:
            v.start()
        try:
            code = cli.main(["run", "--config", str(config), "--duration", "6"])
        finally:
            for v in vehicles:
                v.stop()
    assert code == 0
    flying = [r for r in seen if len(r.tracks) == 2 and all(t.pos_m for t in r.tracks)]
    assert len(flying) > 5
    assert all({name for name, _ in r.paths_m} == {"drone1", "drone2"} for r in flying)


class Recorder:
    def __init__(self, wants_paths):
        self.wants_paths = wants_paths
        self.scans, self.events, self.closed = [], [], 0

    def on_scan(self, result, links=()):
        self.scans.append(result)

    def on_event(self, event):
        self.events.append(event)

    def close(self):
        self.closed += 1


RECORDED = Path(__file__).resolve().parent.parent / "sitl_scenarios" / "recorded"


@pytest.mark.parametrize("paths", [True, False])
def test_replay_takes_the_services_sinks_and_closes_them(paths):
    from daemon.config import Config
    from daemon.offline.replay import DroneLog, replay

    drones = [DroneLog(n, str(RECORDED / "head_on" / f"{n}.tlog")) for n in ("drone1", "drone2")]
    events = []
    sink = Recorder(paths)
    replay(drones, Config(), on_event=events.append, sinks=[sink])
    assert sink.events == events and any(e.event == "alert" for e in events)
    assert sink.closed == 1 and len(sink.scans) > 100
    drawn = [r for r in sink.scans if r.paths_m]
    assert bool(drawn) == paths  # paths only where a sink asks for them


@pytest.mark.slow
def test_a_failing_output_does_not_keep_the_operators_from_their_alert():
    """The dashboard (or any sink) raising on every scan: counted as an internal error, the
    service goes on and each operator still gets the CONFLICT."""
    from daemon.service.sinks import CallbackSink
    from tests.live_helpers import ServiceThread, head_on_pair

    def broken(result, links):
        raise RuntimeError("a bug in an output")

    doc, a, b = head_on_pair()
    with ServiceThread(doc) as st:
        st.service.add_sink(CallbackSink(broken))
        a.start(), b.start()
        assert st.wait_for(lambda: any(e.event == "alert" for e in st.events()), 15)
        st.wait_for(lambda: any(t.startswith("CONFLICT") for t in a.texts()), 5)
        a.stop(), b.stop()
        assert st.thread.is_alive() and st.service.internal_errors >= 1
    assert any(t.startswith("CONFLICT bravo") for t in a.texts())
    assert any(t.startswith("CONFLICT alpha") for t in b.texts())
