"""Test-session setup: import simbench before anything imports mujoco.

``import simbench`` sets ``MUJOCO_GL=egl`` when it is unset, and MuJoCo picks its GL backend
when it is first imported; a test module that imports mujoco first would otherwise leave
offscreen rendering without a context (a hard abort), depending on test order.
"""

import simbench  # noqa: F401
