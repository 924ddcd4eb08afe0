"""Embed the workbench scene in your own viser server

Fly one mission, draw the workbench's 3-D scene (tracks, vehicles, hypotheses, candidate
and selected paths, safety sphere) in a viser server of your own, add your own controls
next to it, and play the mission back. Open the printed address in a browser.

    python examples/05_embed_scene.py                 # plays for 5 s, then exits
    python examples/05_embed_scene.py --seconds 600   # time to look around
"""

from __future__ import annotations

import argparse
import time

import viser

from workbench.app.scene import SceneView, build_scene_data
from workbench.mission import run_missions
from workbench.scenario import Scenario


def main(*, seconds: float = 5.0, port: int = 8090, preset: str = "default", speed: float = 2.0) -> None:
    """Serve one mission's scene on ``port`` and play it back for ``seconds``.

    Args:
        seconds: How long to serve before exiting, s (wall clock).
        port: TCP port on 127.0.0.1.
        preset: A shipped preset name or a TOML file.
        speed: Playback speed, mission seconds per wall-clock second.
    """
    scenario = Scenario.load(preset)
    # keep some particles per re-plan so the hypotheses can be drawn
    batch = run_missions(scenario, record_particles=300)
    data = build_scene_data(batch)

    server = viser.ViserServer(host="127.0.0.1", port=port, verbose=False)
    view = SceneView(server)  # the workbench's scene nodes, in this server's scene
    position, look_at = data.camera
    server.initial_camera.position = position
    server.initial_camera.look_at = look_at
    with server.atomic():
        view.show(data, 0.0)

    # your own GUI beside it: a time slider that scrubs the mission
    slider = server.gui.add_slider("Time (s)", min=0.0, max=round(data.t_end, 2), step=0.02, initial_value=0.0)
    metrics = batch.metrics[0]
    verdict = (f"docked at {metrics['time_to_dock']:.2f} s" if metrics["docked"] else "did not dock")
    server.gui.add_markdown(f"**{scenario.name or preset}**: {verdict}")

    @slider.on_update
    def _(_: object) -> None:
        with server.atomic():
            view.show_time(float(slider.value))

    print(f"serving the scene at http://127.0.0.1:{server.get_port()}", flush=True)
    start = time.monotonic()
    try:
        while (elapsed := time.monotonic() - start) < seconds:
            t = (elapsed * speed) % max(data.t_end, 1e-3)
            slider.value = round(t, 2)  # type: ignore[misc]  # (viser 1.1 types it read-only) moves the scene
            time.sleep(1.0 / 30.0)
    finally:
        server.stop()
    end = [round(float(v), 2) for v in data.follower_p[-1]]
    print(f"played {data.t_end:.2f} s of mission; the follower ended at {end} m")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=5.0, help="serve this long, then exit")
    parser.add_argument("--port", type=int, default=8090)
    parser.add_argument("--preset", default="default")
    parser.add_argument("--speed", type=float, default=2.0, help="playback speed")
    a = parser.parse_args()
    main(seconds=a.seconds, port=a.port, preset=a.preset, speed=a.speed)
