"""How the robot is driven: the gait every physics step, and the controllers' decisions.

:mod:`~sim.control.gait` with :mod:`~sim.control.control_step` (CPG -> feet -> IK ->
position motors, one compiled call per step), :mod:`~sim.control.pursuit` (pure
pursuit's B), :mod:`~sim.control.curvature_feedback`, :mod:`~sim.control.controllers`
(the protocol, the registry, ``baseline``, ``fixed``) and
:mod:`~sim.control.inference_controllers` (``kent2021``, ``proposed``). Builds on
:mod:`sim.world` only. Every public name of these modules is re-exported here
(docs/sim.md).
"""

from sim.control.control_step import (
    ControlKernel,
)
from sim.control.controllers import (
    CONTROLLERS,
    BaselineController,
    Controller,
    FixedController,
    Observation,
    Plan,
    baseline_steering,
    controller_names,
    make_controller,
)
from sim.control.curvature_feedback import (
    CurvatureFeedback,
    CurvatureFeedbackConfig,
)
from sim.control.gait import (
    ContactStats,
    GaitDriver,
    MotorSettings,
)
from sim.control.inference_controllers import (
    InferenceController,
    make_kent2021,
    make_proposed,
    trained_context_range,
)
from sim.control.pursuit import (
    PurePursuit,
    PurePursuitConfig,
    pure_pursuit_curvature,
)

__all__ = [
    "BaselineController",
    "CONTROLLERS",
    "ContactStats",
    "ControlKernel",
    "Controller",
    "CurvatureFeedback",
    "CurvatureFeedbackConfig",
    "FixedController",
    "GaitDriver",
    "InferenceController",
    "MotorSettings",
    "Observation",
    "Plan",
    "PurePursuit",
    "PurePursuitConfig",
    "baseline_steering",
    "controller_names",
    "make_controller",
    "make_kent2021",
    "make_proposed",
    "pure_pursuit_curvature",
    "trained_context_range",
]
