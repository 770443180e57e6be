"""The active-camera simulation layer: base environment, the phases' actions, viewpoints, cameras, executor,
builders."""

from .active_env import ActiveCameraEnv, Keyframe, Phase
from .executor import INVALID, Executor, ExecutorConfig, Status, is_invalid
from .resets import reset_envs
from .viewpoints import GRIDS, PAPER_GRID, RELEASED_GRID, ViewpointGrid

__all__ = ["ActiveCameraEnv", "Keyframe", "Phase", "reset_envs", "Executor", "ExecutorConfig", "Status", "INVALID",
           "is_invalid", "ViewpointGrid", "PAPER_GRID", "RELEASED_GRID", "GRIDS"]
