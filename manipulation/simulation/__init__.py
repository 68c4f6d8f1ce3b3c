"""Execution in MuJoCo: the model generated from the scene (``mjcf.py``), the map between
our configuration vector and MuJoCo's (``layout.py``), and the running simulation that
controllers drive (``simulator.py``). The API is summarised in docs/simulation.md."""

import os

# headless rendering: MuJoCo picks its GL backend when first imported
os.environ.setdefault("MUJOCO_GL", "egl")


from manipulation.simulation.layout import ConfigurationMap  # noqa: E402
from manipulation.simulation.mjcf import MujocoScene, build_mujoco_model  # noqa: E402
from manipulation.simulation.simulator import Simulator  # noqa: E402

__all__ = ["ConfigurationMap", "MujocoScene", "Simulator", "build_mujoco_model"]
