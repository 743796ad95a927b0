"""The names the CLI's flags offer, known without importing the services behind them.

The services' own tables hold callables that load MuJoCo, pinocchio and zenoh; the CLI builds
its parser from these copies instead, and the tests check each against its table.
"""

from __future__ import annotations

from typing import Final

__all__ = ["BACKEND_NAMES", "CONTROL_LAW_NAMES", "TIMING_MODES"]

# robot_server.BACKENDS, sorted
BACKEND_NAMES: Final = ("fci", "sim")
# robot_server.TimingMode's values, in its order
TIMING_MODES: Final = ("lockstep", "realtime")
# controller.CONTROL_LAWS, sorted
CONTROL_LAW_NAMES: Final = ("baseline", "guarded", "hold", "monitor", "plan")
