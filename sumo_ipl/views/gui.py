"""Watching an episode in sumo-gui: is there a display, the GUI's SUMO options, and the cars' colours.

The human car is coloured by the planner's belief that it is conservative (red = aggressive ..
yellow .. green = conservative; grey when the planner reports no belief), the ego by its action.
Nothing here talks to SUMO: the colours go through :meth:`sumo_ipl.world.sumo.Sumo.set_color` from the
co-simulation's ``on_decision`` hook.
"""

from __future__ import annotations

import os
import socket
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Callable

from ..errors import InputError
from ..planners.base import Decision
from ..world.scenario import Scenario
from ..world.state import Observation, RobotAction, human_column

if TYPE_CHECKING:
    from ..world.sumo import Sumo

RGBA = tuple[int, int, int, int]
NO_BELIEF_RGBA: RGBA = (150, 150, 150, 255)
ACTION_RGBA: dict[RobotAction, RGBA] = {
    RobotAction.ACCELERATE: (0, 90, 255, 255),   # blue
    RobotAction.KEEP: (255, 255, 255, 255),      # white
    RobotAction.DECELERATE: (255, 0, 255, 255),  # magenta
    RobotAction.SWITCH_LEFT: (0, 230, 230, 255),  # cyan
    RobotAction.SWITCH_RIGHT: (0, 230, 230, 255),
}
DEFAULT_DELAY_MS = 100  # sumo-gui's pause per step [ms]: 100 plays 0.1 s steps in about real time
X11_SOCKET_DIR = Path("/tmp/.X11-unix")


def belief_rgba(p_conservative: float | None) -> RGBA:
    """Red (P = 0, aggressive) through yellow (0.5) to green (1, conservative); grey if unknown."""
    if p_conservative is None or not 0.0 <= p_conservative <= 1.0:  # NaN fails both comparisons
        return NO_BELIEF_RGBA
    p = float(p_conservative)
    return (round(230 * min(1.0, 2.0 * (1.0 - p))), round(200 * min(1.0, 2.0 * p)), 0, 255)


def action_rgba(action: RobotAction) -> RGBA:
    """The ego's colour for its action in force."""
    return ACTION_RGBA[action]


def colour_cars(scenario: Scenario) -> Callable[[Sumo, Observation, Decision], None]:
    """An ``on_decision`` hook for :func:`sumo_ipl.cosim.episode.run_episode` that colours the ego by its action
    and every human by the planner's belief about it."""
    ego_id = scenario.ego.id
    humans = [(v.human.id, human_column("belief_conservative", i)) for i, v in enumerate(scenario.pairs)]

    def on_decision(sim: Sumo, obs: Observation, decision: Decision) -> None:
        for human_id, belief in humans:
            sim.set_color(human_id, belief_rgba(decision.info.get(belief)))
        sim.set_color(ego_id, action_rgba(decision.action))

    return on_decision


def sumo_gui_args(delay_ms: int = DEFAULT_DELAY_MS) -> tuple[str, ...]:
    """sumo-gui options: start at once, pause ``delay_ms`` per step, close when the episode is done."""
    return ("--start", "true", "--quit-on-end", "true", "--delay", str(int(delay_ms)))


def display_problem(environ: dict[str, str] | None = None) -> str | None:
    """Why no window can open here (None if one can). Checked before SUMO starts, because the TraCI
    client would otherwise retry its connection to a sumo-gui that died at once for about a minute."""
    env = os.environ if environ is None else environ
    if not sys.platform.startswith(("linux", "freebsd")):
        return None
    display = env.get("DISPLAY", "")
    if not display:
        return "no DISPLAY is set" + (" (sumo-gui needs X11, not Wayland)" if env.get("WAYLAND_DISPLAY") else "")
    host, _, rest = display.rpartition(":")
    number = rest.split(".")[0]
    if not number.isdigit():
        return f"DISPLAY={display!r} is malformed"
    if host in ("", "unix"):
        if (X11_SOCKET_DIR / f"X{number}").exists() or _abstract_x_socket(number):
            return None
        return f"no X server is listening on DISPLAY={display}"
    try:
        with socket.create_connection((host, 6000 + int(number)), timeout=1.0):
            return None
    except OSError:
        return f"the X server of DISPLAY={display} cannot be reached"


def check_display() -> None:
    """Raise a one-line :class:`InputError` unless sumo-gui can open a window here."""
    problem = display_problem()
    if problem:
        raise InputError(f"sumo-gui needs a display and {problem}; run under xvfb-run or drop --gui")


def _abstract_x_socket(number: str) -> bool:
    try:
        text = Path("/proc/net/unix").read_text()
    except OSError:
        return False
    return f"@/tmp/.X11-unix/X{number}\n" in text or text.rstrip().endswith(f"@/tmp/.X11-unix/X{number}")
