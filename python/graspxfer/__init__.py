"""graspxfer: category-level grasp transfer with non-rigid registration.

The pipeline lives in the C++ core (graspxfer._core); this package is a thin, typed front end.
Submodules: cpd, completion, io, perception, templates, recognition, transfer, quality, collision,
refinement, kinematics, planner, demo_data, demo, report, cli; sim (grasp execution in physics, the
optional [sim] extra, imported on its own: ``from graspxfer import sim``).
"""
from __future__ import annotations

from . import _core
from ._core import (
    AffineWarp,
    ComposedWarp,
    ConfigError,
    Error,
    Grasp,
    IOError,
    NonrigidWarp,
    RigidWarp,
    Robot,
    Warp,
    compose,
)
from . import collision, completion, cpd, demo_data, io, kinematics, perception, planner, quality, recognition, refinement
from . import templates, transfer
from .collision import CollisionScene, CollisionSceneOptions, GripperModel, GripperPart, Obstacle
from .completion import (
    CompletedObject,
    CompletionOptions,
    PoseRefinement,
    PoseRefinementOptions,
    VisibilityOptions,
    complete_object,
    is_single_view,
    refine_grasp_pose,
    visible_points,
)
from .planner import CandidateGrasp, GraspPlan, Planner, PlannerConfig, ScenePlan
from .quality import GraspEvaluator, GraspQuality, QualityOptions, QualityStatus, evaluate_grasp, evaluate_grasps
from .recognition import (
    AlignOptions,
    AlignResult,
    Criterion,
    RecognitionOptions,
    RecognitionResult,
    Recognizer,
    ShapeSignature,
    TemplateScore,
    align,
    canonical_form,
    cloud_diameter,
    dissimilarity,
    geodesic_distances,
    recognize,
    shape_distance,
    shape_signature,
)
from .refinement import RefinementOptions, RefinementResult, RefinementStatus, refine_orientation
from .templates import TEMPLATE_SCHEMA_VERSION, Template, TemplateDatabase, teach_template
from .transfer import TransferredGrasp, transfer_grasps

__version__: str = _core.__version__

__all__ = [
    "AffineWarp", "AlignOptions", "AlignResult", "CandidateGrasp", "CollisionScene", "CollisionSceneOptions",
    "CompletedObject", "CompletionOptions", "PoseRefinement", "PoseRefinementOptions", "VisibilityOptions",
    "cloud_diameter", "complete_object", "completion", "is_single_view", "refine_grasp_pose", "visible_points",
    "ComposedWarp", "ConfigError", "Criterion", "Error", "Grasp", "GraspEvaluator", "GraspPlan", "GraspQuality",
    "GripperModel", "GripperPart", "IOError", "NonrigidWarp", "Obstacle", "Planner", "PlannerConfig",
    "QualityOptions", "QualityStatus", "RecognitionOptions", "RecognitionResult", "Recognizer", "RefinementOptions",
    "RefinementResult", "RefinementStatus", "RigidWarp", "Robot", "ScenePlan", "ShapeSignature", "TEMPLATE_SCHEMA_VERSION",
    "Template", "TemplateDatabase", "TemplateScore", "TransferredGrasp", "Warp", "align", "canonical_form", "collision", "compose",
    "cpd", "demo_data", "dissimilarity", "evaluate_grasp", "evaluate_grasps", "geodesic_distances", "io", "kinematics", "perception",
    "planner", "quality", "recognition", "recognize", "refine_orientation", "refinement", "shape_distance",
    "shape_signature", "teach_template",
    "templates", "transfer", "transfer_grasps", "__version__",
]
