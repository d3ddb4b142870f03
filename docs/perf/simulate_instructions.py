"""Instructions of one 10 s fishhook ``simulate()`` at 80 km/h, counted by callgrind alone.

``simulate`` is called through a ctypes callback so that callgrind counts only it
(``--toggle-collect=closure_fcn``): plant building, imports and the controller's
design are outside. Modes: ``none``, ``CTRL`` (a built-in controller, e.g. ``rsc``),
``replay CTRL FILE`` (CTRL's commands recorded in FILE by ``record CTRL FILE``,
returned in turn with no controller: the physics of CTRL's trajectory).
Use ``simulate_instructions.sh``, which runs the three for one controller.
"""

import ctypes
import pickle
import sys

from bench.benchmarks.closed_loop import _timed_run
from bench.sim.config import RunConfig
from bench.sim.loop import simulate
from bench.sim.runner import build


def config(ctrl: str) -> RunConfig:
    return RunConfig(scenario="fishhook", controller=ctrl, duration_s=10.0, control_hz=100.0)


def main(argv: list[str]) -> None:
    mode, ctrl = argv[0], argv[1] if len(argv) > 1 else argv[0]
    if mode == "record":
        rec: list = []
        _timed_run(config(ctrl), record=rec)
        with open(argv[2], "wb") as f:
            pickle.dump(rec, f)
        return
    cfg = config(ctrl)
    parts = build(cfg)
    callback = parts.callback
    if mode == "replay":
        with open(argv[2], "rb") as f:
            it = iter(pickle.load(f))
        callback = lambda meas: next(it)  # noqa: E731

    def run() -> None:
        simulate(
            parts.plant,
            parts.scenario,
            callback=callback,
            control_dt=parts.control_dt,
            duration=cfg.duration_s,
        )

    ctypes.CFUNCTYPE(None)(run)()


USAGE = "usage: simulate_instructions.py none | CTRL | record CTRL FILE | replay CTRL FILE"

if __name__ == "__main__":
    args = sys.argv[1:]
    if not args or (args[0] in ("record", "replay") and len(args) != 3):
        print(USAGE, file=sys.stderr)
        sys.exit(2)
    from models.validate import ConfigError

    try:
        main(args)
    except (ConfigError, OSError) as e:  # an unknown controller, a file that cannot be used
        print(f"simulate_instructions: {e}", file=sys.stderr)
        sys.exit(2)
