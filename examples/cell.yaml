# examples/cell.yaml: the planner config of the demo cell (graspxfer demo, scripts/example.sh),
# every field with its documentation (the comment of the field in cpp/include/graspxfer/*.hpp).
#
# Load it with graspxfer.PlannerConfig.load("examples/cell.yaml") or graspxfer plan --config.
# Every field is optional: a missing one keeps its default. Regenerate from any config with
# graspxfer config [--config FILE] [--T-base-camera T] --out cell.yaml.
#
# A real cell changes T_base_camera (its hand-eye calibration, camera pose in the robot base frame),
# table_plane (plan() of single objects; plan_scene() finds the table itself) and the gripper.

# The camera in the robot base frame.
T_base_camera: [[1.0, 0.0, 0.0, 0.45], [0.0, -0.894427190999916, 0.4472135954999579, -0.29999999999999993], [0.0, -0.4472135954999579, -0.8944271909999159, 0.5999999999999999], [0.0, 0.0, 0.0, 1.0]]
# The grasp centre (gripper frame) in the robot's tip frame (tool0 for the FANUC): gripper length
# along the tool z. Default: 0.15 m in front of the flange, axes aligned.
T_flange_grasp: [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.15], [0.0, 0.0, 0.0, 1.0]]
# The whole arm (arm.hpp): an orientation is executable only when the robot's links are free of the
# table, the keep-out boxes, the scene's other objects and each other at the grasp and along the
# approach and the lift; the plan carries that joint path (GraspPlan::trajectory).
arm:
  # Pairs of links that may touch, besides neighbouring bodies, those in contact at the zero
  # configuration and those the URDF declares (<disable_collisions>), e.g. [{"a": "link_3", "b":
  # "gripper"}]. At most 1000.
  allowed_collisions: []
  # Check the arm's links at the grasp and along the path when the robot has link geometry (the built-
  # in FANUC has). A robot without any keeps the gripper-only check; the plan says so.
  enabled: true
  # m, the lift after the grasp, along the base's +z; 0 = no lift
  lift_height: 0.1
  # m, the most the TCP may leave the straight line between neighbouring samples
  max_deviation: 0.005
  # rad (m for prismatic joints), the most any joint moves between neighbouring samples
  max_joint_step: 0.3
  # m, voxel edge of the scene points the links are checked against
  obstacle_resolution: 0.01
  # m, Cartesian spacing of the path's IK samples
  path_step: 0.01
  # also links against links (and the gripper against the arm)
  self_collision: true
# plan_scene(): the gripper (at the grasp and on its approach) and the arm's links keep clear of the
# scene's other segmented objects (their points as octrees). False: each object is planned as if alone
# on the table (before issue 29).
avoid_other_objects: true
# octree resolution (the table plane is set per scene)
collision:
  # octree voxel edge, m
  resolution: 0.003
# The object model grasps are evaluated and collision-checked on: the observed cloud completed by the
# warped template (completion.hpp; on by default), or the observed cloud alone.
completion:
  # predicted points this close to an observed point are dropped; 0 = 1.5 x the observed point spacing
  duplicate_radius: 0.0
  # Planner: plan on the completed model (true, the default) or on the observed cloud alone (false:
  # the paper's behaviour, exactly as before completion existed). complete_object() itself ignores it.
  enabled: true
  # predictions where the warp stretches more than this (s_max / s_min) are dropped
  max_distortion: 3.0
  # observed points take template normals from this far; 0 = 2 x the larger point spacing (observed,
  # predicted)
  normal_radius: 0.0
  # carving margin along a ray: depth noise of the sensor plus the warp's residual
  sensor_noise: 0.004
  # the camera in the cloud's frame (clouds are in the camera frame)
  viewpoint: [0.0, 0.0, 0.0]
# parallel-jaw gripper geometry (collision, max opening)
gripper:
  # added to each side of the grasp width when the gripper approaches
  clearance: 0.005
  # finger extent along z, from the palm face to the fingertip
  finger_length: 0.05
  # finger extent along y (outwards from the pad)
  finger_thickness: 0.01
  # the fingertips lie this far beyond the grasp centre along +z
  finger_tip: 0.01
  # finger extent along x
  finger_width: 0.022
  # distance between the finger pads fully open
  max_opening: 0.085
  # palm extent along x, y, z, behind the fingers
  palm_size: [0.06, 0.13, 0.07]
# IK solver settings
ik:
  # iterations per numeric attempt (Dls, KdlNr)
  max_iterations: 100
  # solver
  method: "auto"
  # rad, angle of R_target R^T
  orientation_tolerance: 1e-08
  # m, at the TCP
  position_tolerance: 1e-08
  # seed of the restart configurations (Dls)
  random_seed: 0
  # s, numeric solvers: no restart begins after it (the first attempt always runs)
  timeout: 0.005
# Joint configuration IK prefers (nearest solution); empty = zero clamped into the limits.
ik_seed: []
# Boxes in the robot base frame the gripper must stay out of, at the grasp and on its approach
# (fixtures, walls, a camera mount): an orientation whose gripper touches one is not used (collision
# hits Obstacle::KeepOut). At most 1000. Each: center [x, y, z] (m), rotation (3 rows), extents
# [x, y, z] (m, full side lengths), e.g. [{"center": [0.6, 0.0, 0.3], "extents": [0.2, 0.05, 0.6]}].
keep_out: []
# With a table plane: a grasp whose centre lies less than gripper.finger_tip above the table (its
# fingertips would reach it) and whose closing axis leaves the table plane by at most this angle is
# levelled: the closing axis is turned into the table plane about the grasp centre, and the levelled
# grasp replaces it when it passes the quality stage. A part lying flat has upright sides, a one-view
# registration tilts it by a few degrees, and a tilted gripper cannot reach down far enough to hold
# it. Rad; 0 = never.
level_near_table: 0.2618
# plan_scene(): each object is planned from its own cut of the scene: segmented again from the raw
# points in a box about it (its extent grown by 6 cm or a quarter of its size, on a fixed 2 cm
# lattice), with that cut's support plane. Points added outside the box (another part 30 cm away)
# then leave its plan bit-identical. False: the cloud and plane of the scene's segmentation.
local_cut: true
# Fraction of an object's points that may lie under another object's (within 1 cm across the table,
# more than 1 cm higher) for it to count as uncovered (prefer_accessible).
max_covered: 0.05
# Grasps whose warp Jacobian has s_max / s_min above this are distrusted (quality set negative).
max_distortion: 3.0
# Objects with fewer points are not planned (PlanStatus::TooFewPoints): registration of a few dozen
# points says little, and such clusters are mostly fragments (a handle cut off its mug, a strip of
# table edge). 40 points is about 10 cm^2 of surface at the default 5 mm voxel.
min_object_points: 40
# threads for recognition and quality; 0 = all cores
num_threads: 0
# plan_scene(): plan every object and take the best executable grasp (false: stop at the first).
plan_all_objects: true
# Local search about each transferred pose for the most robust grasp on the object model
# (pose_refinement.hpp; off by default, see there), contacts kept on the taught grasp's parts.
pose_refinement:
  # weight of the antipodal score in the pose score
  antipodal_weight: 0.25
  # grid values of dz (odd)
  approach_steps: 7
  # grid values of dy (odd; 1 = no search along it)
  closing_steps: 3
  # weight of the distance from the transferred pose
  displacement_weight: 0.1
  # Planner: refine every transferred grasp, or keep the transferred poses (false, the default: as
  # before refinement existed). refine_grasp_pose() itself ignores it. Off by default because physics
  # says so: fewer of the chosen grasps hold in graspxfer.sim with it, since its objective (the
  # quality model's robustness) does not predict holding well enough; on one-view clouds it raises the
  # executable rate (numbers: benchmarks/README.md, "Numbers behind the defaults").
  enabled: false
  # Planner, when `enabled` is false: a template none of whose transferred grasps gives an executable
  # plan has them refined and searched again (a transferred pose that misses the quality stage by a
  # little, e.g. a contact a millimetre past the off-axis bound, is moved onto the part). Plans with
  # an executable transferred grasp are never changed by it.
  fallback: true
  # +- dz, along the approach axis
  max_approach_shift: 0.009
  # +- dy, along the closing axis
  max_closing_shift: 0.004
  # +- rotation about the approach axis (15 deg)
  max_rotation: 0.2618
  # +- tilt of the closing axis towards the approach (10 deg)
  max_tilt: 0.1745
  # Planner: a refined grasp's contacts must stay on the taught grasp's parts: the template point each
  # contact corresponds to (through the completed model) lies within this of the taught contact on the
  # template (template frame, m). 0 = no such check.
  part_radius: 0.02
  # margin (grid steps) at which a pose counts as fully robust along an axis
  robust_steps: 2
  # grid values of the rotation (odd)
  rotation_steps: 5
  # grid values of the tilt (odd; 1, the default, keeps the closing axis's tilt as transferred: tilted
  # axes slip in physics)
  tilt_steps: 1
# plan_scene(): objects are planned in order of accessibility (those no other object lies on first,
# highest first), and one another object lies on is chosen only when no uncovered object has an
# executable grasp (the top of a pile first). false: segmentation order, the best grasp anywhere.
prefer_accessible: true
# plan_scene(): prefer an object with transferred grasps to one with sampled grasps when both are
# executable (true, the default), whatever their scores; false: the best score wins.
prefer_known: true
# contacts, isotropy, epsilon, antipodal score
quality:
  # a contact patch centroid farther than this from the axis is OffAxis; grown to the cloud's spacing
  # at the contact (nearest-neighbour distance), up to search_radius
  axis_tolerance: 0.004
  # reference point of the wrenches; unset = the cloud centroid
  centre_of_mass: null
  # L for the torque scaling; 0 = RMS radius of the cloud about the reference
  characteristic_length: 0.0
  # points within this of a jaw's first point along the axis form its contact patch; the two patches
  # must be farther apart
  contact_depth: 0.002
  # Coulomb friction coefficient mu (antipodal test, epsilon)
  friction: 0.5
  # k, edges of the polygon replacing each friction cone (epsilon)
  friction_cone_edges: 8
  # true: the cone test and antipodal score use the contact normals' components across the approach
  # axis only. A flat pad is long along the approach, so a flank that slopes along it (a rounded or
  # voxelised edge of a flat part: a voxel mixing its top face and side wall) meets the pad face at
  # its widest section rather than pushing the part along the approach. On the ACRONYM mug (Panda,
  # physics-simulated outcomes) this raises the ROC AUC of the antipodal score from 0.63 to 0.68.
  # false: the full 3-D angle (point-finger model).
  ignore_approach_tilt: true
  # true: normals point out of the object (an inward normal fails the cone test); false: sign ignored
  oriented_normals: false
  # points this close to the closing axis are contact candidates; at least the cloud's point spacing
  search_radius: 0.005
  # soft-finger torsion limit per unit normal force, m (epsilon)
  torsional_friction: 0.005
# Metric ordering the candidates. The antipodal score by default: it predicts which grasps hold in
# physics best of the three (graspxfer.sim, benchmarks/sim_metric_study.py: ROC AUC 0.731 against
# epsilon 0.676 and the paper's isotropy 0.643 on the demo grasps that reach the close; 0.683 / 0.427
# / 0.350 against ACRONYM's own labels on its mug).
rank_by: "antipodal"
# category by registration residual
recognition:
  # per-template alignment
  align:
    # kernel width (normalised units); paper default
    beta: 2.0
    # rigid CPD iterations per hypothesis
    coarse_iterations: 8
    # points per cloud when scoring hypotheses
    coarse_points: 100
    # initial sigma^2 (units of the object's squared RMS radius): keeps each hypothesis in its own
    # basin
    coarse_sigma2: 0.05
    # RMS Hencky strain (dimensionless) that triggers extra_starts
    extra_start_strain: 0.5
    # More starts for a bent instance: when the winning start needed an RMS strain above
    # extra_start_strain, the non-rigid stage also runs from up to extra_starts further distinct rigid
    # fits (the next hypotheses after `keep`, refined the same way); the lowest D + strain penalty
    # still wins. An articulated part seen from one side can need a pose far down the rigid ranking; a
    # fit that needed little bending costs nothing more (0 turns it off). recognize() tries them only
    # for the two best-ranked templates (the only ones whose fit decides anything).
    extra_starts: 2
    # rigid CPD iterations of the refinement
    fine_iterations: 40
    # points per cloud of the rigid refinement
    fine_points: 300
    # also try each hypothesis upside down
    flips: true
    # distinct hypotheses refined further
    keep: 3
    # smoothness; paper default
    lambda: 50.0
    # try all three object axes, not only the one of matching rank
    match_all_axes: true
    # run the non-rigid stage
    nonrigid: true
    # non-rigid CPD iterations
    nonrigid_iterations: 30
    # template points carrying the displacement field
    nonrigid_points: 400
    # The best rigid fits the non-rigid stage starts from; the start with the lowest D + strain_weight
    # * strain * rms_radius(object) wins. An articulated or bent instance often fits the template best
    # rigidly in a pose the warp cannot bend out of; a runner-up pose it can.
    nonrigid_starts: 3
    # object points the field is fitted to
    nonrigid_target_points: 600
    # estimate a uniform scale (instances of a category differ in size)
    scale: true
    # Weight of the non-rigid stage's RMS Hencky strain (dimensionless) against D / rms_radius(object)
    # in the start selection and in Criterion::Deformation.
    strain_weight: 0.1
    # CPD relative objective tolerance
    tol: 0.0001
    # CPD outlier weight (clutter, missing parts)
    w: 0.1
    # turns about the matched axis (360 / yaw_steps degrees apart)
    yaw_steps: 8
  # Weight of the uncovered fractions, (1 - object_coverage) + (1 - template_coverage), of the warp in
  # the unknown decision (not in the ranking). A warp flexible enough to bend a template onto most
  # compact shapes leaves a small mean residual on a bowl or a box; it does not cover the bowl's floor
  # or find the template's handle in the box. 0 decides on the residuals alone (the behaviour before,
  # at unknown_threshold 0.15).
  coverage_weight: 0.75
  # which score ranks the templates and decides "unknown"
  criterion: "deformation"
  # Farthest-point subsample size of the canonical forms (their cost is O(points^3)).
  intrinsic_points: 200
  # Weight w of the intrinsic score in the ranking: a template ranks by the better (lower) of its
  # extrinsic score, (score - D_sampling) / rms_radius(object), and w times its intrinsic score, the
  # same quantity for its canonical form registered rigidly (with scale) to the object's
  # (canonical_form.hpp). The warp cannot bend a cable from an S into a U, a joint far round or pliers
  # from shut to open; the canonical forms of both poses are the same. Both scores are residuals
  # relative to the object's size, so 1 (the default) weighs them alike; 0 ranks by the extrinsic
  # score alone, as the paper does. An object either score explains is known
  # (RecognitionResult::normalized_score). The grasps are still transferred by the warp, so a template
  # chosen for its intrinsic score alone may yield grasps that fail the quality check. It lifts
  # classification on the built-in demo data, full and one view, and changes nothing on the real
  # objects; it costs about half the rest of recognition (numbers: benchmarks/README.md, "Numbers
  # behind the defaults"). A Recognizer computes the template forms once.
  intrinsic_weight: 1.0
  # Fragments: a template whose diameter differs from the object's by more than this factor (either
  # way) cannot explain it; when no template is within it the object is unknown, with a reason.
  # Instances of one category differ in size by less (the YCB cups 065-a..j span 1.8x); a handle cut
  # off its mug or a strip of a box is far smaller. 0 = no size check.
  max_size_ratio: 2.5
  # A template explains an object (may call it known) only when its rigid fit alone covers at least
  # this fraction of the object's points; a template's own min_rigid_coverage (calibrated from example
  # scans of its category: graspxfer.recognition.calibrate_rigid_coverage) replaces it. 0.7: the
  # least-covered correctly recognised tuning object of the real meshes (0.81) less 0.1. 0 turns the
  # check off.
  min_rigid_coverage: 0.7
  # Neighbourhood radius of the shape signatures, metres (raised to 3 point spacings on sparse
  # clouds): the scale of a gripper jaw's contact, where a cable is a line and a wrench a plate.
  shape_radius: 0.02
  # Weight of shape_distance(template, object) (dimensionless, in [0, 1]) in the ranking, against the
  # normalised score. 0 (the default) ranks by the registration alone, as the paper does. Worth
  # turning on (~1.5) where categories differ in the kind of surface (tubes, plates, boxes) and
  # instances bend further than the warp follows, as on the built-in demo data. Off by default because
  # within a category of real flat tools the local shape varies as much as between categories (a box
  # wrench then ranks as pliers or a clamp), and on single partial views it lowers classification
  # (numbers: benchmarks/README.md, "Numbers behind the defaults").
  shape_weight: 0.0
  # Shortlist (a catalogue of many templates): before any alignment, every template that passes the
  # size check (max_size_ratio) is ranked by the distance between a cheap pose-invariant descriptor of
  # its cloud and the object's (TemplateScore::descriptor_distance: principal extent ratios of the
  # cloud and of its canonical form, the D2 distribution of point-pair distances, the size;
  # recognition.cpp says why these), and the coarse-to-fine alignment runs only on the shortlist_min
  # nearest and every other within shortlist_margin of the nearest. The rest are reported unaligned
  # (TemplateScore::aligned false, scores +inf) and cannot be chosen. A database of at most
  # shortlist_min templates is aligned exhaustively (the results are those of shortlist = false, bit
  # for bit); false aligns every template always. On a catalogue of 100 templates (6 demo categories,
  # benchmarks/bench_catalogue.py) the defaults align about 8.5 and classify as the exhaustive
  # recognition does (benchmarks/README.md).
  shortlist: true
  # Also aligned: every template whose descriptor distance is at most this much above the nearest
  # template's (dimensionless, >= 0; on the demo data the nearest is ~0.1 away, the median template
  # ~1).
  shortlist_margin: 0.05
  # Fewest templates aligned in full (>= 1): the nearest by descriptor distance.
  shortlist_min: 8
  # "unknown" when every template's unexplained score exceeds this (TemplateScore::unexplained,
  # RecognitionResult::normalized_score): the smaller of the warp's residual (normalized_score) plus
  # coverage_weight times the fractions of the object and of the visible warped template it leaves
  # uncovered, and intrinsic_weight times the canonical forms' residual. 0.18 and coverage_weight 0.75
  # were chosen on the tuning part of the real objects (half the category meshes and half the untaught
  # YCB objects of ../shared) together with the demo data: above every correctly recognised tuning and
  # demo object (the highest scores 0.153) with a margin of about 15 %. One camera view: the tuning
  # part's untaught views are called unknown 43 % of the time (21 % before), the evaluation part's 25
  # % (14 % before), every known object stays known, and so does every demo object. ROC and what it
  # trades: benchmarks/eval_open_set.py, benchmarks/README.md "Open set".
  unknown_threshold: 0.18
  # the camera in the cloud's frame (clouds are in the camera frame)
  viewpoint: [0.0, 0.0, 0.0]
  # One-sided views: when the object cloud is one camera view taken from `viewpoint` (is_single_view,
  # visibility.hpp: the viewpoint outside the cloud and >= 85 % of the points visible from it), the
  # template-to-object term of D counts only the warped template points that camera could see (facing
  # it and not hidden by the rest of the warped template), so the unseen back of a template does not
  # count against the match. Fused views from all round are scored as before. false: always the full D
  # (eq. 17-18 literally).
  visible_only: true
# eq. 21 orientation search (T_grasp_tcp is derived)
orientation_search:
  # rad, half-angle of the approach cone, in (0, pi]; pi = any direction
  approach_cone_angle: 3.141592653589793
  # Direction (robot base frame) the gripper should move along into the grasp, e.g. (0, 0, -1):
  # straight down; (0, 0, 0) = no cone. With approach_cone_angle, an orientation whose approach (the
  # gripper's +z) is farther than that angle from this axis is not used.
  approach_cone_axis: [0.0, 0.0, 0.0]
  # m, the straight approach starts this far behind the grasp; the gripper swept over it must be free
  # (0 = the grasp pose alone)
  approach_distance: 0.05
  # m, step of the approach-depth search on collision; 0 = never back off
  backoff_step: 0.001
  # evaluate every sample (IK and collision) of each searched candidate
  exhaustive: false
  # also try the gripper turned by pi about its approach axis
  include_flipped: true
  # C of eq. 21; must exceed 1, the largest deviation
  infeasible_cost: 10.0
  # search at most this many candidates (0 = all)
  max_candidates: 0
  # rad, in [-pi/2, pi/2]: the gripper must come from at least this far above the base's xy plane (the
  # elevation, seen from the grasp, of the point the approach starts from: pi/2 straight from above, 0
  # horizontal); -pi/2 = no limit. Grasps from under the table plane are refused by 0.
  min_approach_elevation: -1.5707963267948966
  # backing off keeps at least this fraction of the object's extent along the approach between the
  # pads covered by the pads (0 = no such bound)
  min_pad_cover: 0.5
  # m, the fingertips must still reach this far past the grasp centre along the approach
  min_tip_reach: 0.0
  # N, samples over 360 deg about the grasp axis (the original included)
  num_rotations: 36
  # search every orientation without backing off before any with it
  prefer_full_depth: true
  # skip candidates whose quality is negative (rejected by the quality stage)
  skip_negative_quality: true
# A known object whose transferred grasps (every template tried) give no executable grasp: also try
# grasps sampled on its cloud (on by default: a grasp without the taught intent, marked source
# "sampled", is better for the cell than none). false: no grasp then (the behaviour before).
sample_on_failure: true
# Model-free grasps (sampling.hpp) for objects no template explains (unknown_objects) and, with
# sample_on_failure, for known objects whose transferred grasps all fail. finger_tip and finger_width are the gripper's.
sampling:
  # ranking: antipodal score - com_weight * |centre - centroid| / rms_radius
  com_weight: 0.5
  # grid cell and column spacing of the support completion
  completion_step: 0.004
  # with a table: seeds whose normal leaves the table plane by more are skipped (30 deg)
  max_axis_tilt: 0.5236
  # best sampled grasps returned (handed to the orientation search)
  max_grasps: 30
  # grasp centres of returned grasps at least this far apart (or closing axes > 20 deg apart)
  min_separation: 0.008
  # the thinnest part the jaws close on (contact distance)
  min_width: 0.004
  # seed points (farthest-point subsample of the model)
  num_seeds: 300
  # with a table: add the swept footprint outline (support_completion()) to the model
  support_completion: true
  # with a table: the grasp centre is raised to finger_tip + this above it
  tip_clearance: 0.003
# plan_scene(): scene -> object clouds
segmentation:
  # m; scene points this close to the snapshot are background
  background_distance: 0.01
  # m; neighbourhood radius (at least ~2 voxel sizes)
  cluster_eps: 0.01
  # a point is core when its eps-neighbourhood (itself included) has this many
  cluster_min_points: 6
  # weight of colour (RGB distance / 255) in supervoxel growth; used when colours are given
  color_importance: 0.2
  # A segment is of one colour when the median distance of its points' chromaticities
  # (r, g, b) / (r + g + b) from its mean chromaticity is at most this.
  color_uniformity: 0.04
  # rad; two adjacent supervoxels whose surfaces meet concavely at more than this angle are not joined
  # (LCCP's concavity tolerance; convex connections always join)
  concavity_tolerance: 0.35
  # m; such a segment joins every segment within cluster_eps of it, or else the nearest one within
  # this distance (a rim seen edge-on leaves a gap of a few centimetres between inside and outside)
  container_distance: 0.04
  # a segment is seen from inside when mean((c - p).n) / rms(|c - p|) over its points p with normals n
  # (towards the viewpoint) and centroid c exceeds this: convex shapes score below 0, flat ones 0, the
  # inside of a cup 0.05-0.5 (its rim and floor flatten the score)
  container_score: 0.05
  # rad; objects that touch meet in a concave crease: two points whose normals close up by more than
  # this are not neighbours, and a point on such a crease is not core. 0 = plain distance DBSCAN.
  crease_angle: 0.35
  # a point is on a crease when at least this share of its eps-neighbourhood meets it sharply
  # concavely (normals for this test are estimated within cluster_eps)
  crease_fraction: 0.3
  # keep only points inside `roi`
  crop: false
  # Pieces of one object seen around an occluder (method Lccp, with colours): two segments of at
  # least min_cluster_points that do not touch join when nearer than occluded_gap, each of one colour
  # and of nearly the same chromaticity (occluded_color_distance), and the gap between them hidden
  # from the camera by something nearer (never seen through onto the table).
  join_occluded: true
  # LCCP cuts at any concave supervoxel connection, also inside one part (the joint of pliers): two
  # segments join again when fewer than crease_fraction of the point pairs within cluster_eps across
  # their seam meet in a sharp concave crease (crease_angle), as DBSCAN's crease test
  join_smooth_seams: true
  # Flat parts lying on the table (a wrench, pliers) sink into the removal band of the support plane
  # or of the background snapshot. Removed points higher than this many noise sigmas (robust, of the
  # band) above the surface around them (the band's median within 4 cluster_eps; at least
  # plane_distance / 8, or background_distance / 8) come back when they are dense: cluster_min_points
  # of them, or of the points kept, within cluster_eps. Table noise that high is scattered. 0 = off.
  low_part_sigmas: 2.5
  # Cluster size limits, in points of the voxelised cloud
  max_cluster_points: 25000
  # remove up to this many dominant planes (table, floor, wall); 0 = none
  max_planes: 3
  # Containers (method Lccp): LCCP cuts the concave inside of a cup or bowl off its convex outside
  merge_containers: true
  # Clustering
  method: "lccp"
  # Cluster size limits, in points of the voxelised cloud
  min_cluster_points: 20
  # a segment of fewer supervoxels joins its largest neighbour
  min_segment_supervoxels: 8
  # weight of normal difference in supervoxel growth
  normal_importance: 4.0
  # m; PCL normal estimation radius
  normal_radius: 0.015
  # k of the mean k-NN distance; 0 switches the step off
  # pieces with no seam between them are one object only on strong colour evidence: a tighter bound
  # than seam_color_distance
  occluded_color_distance: 0.02
  # m; pieces farther apart stay apart (0 = off)
  occluded_gap: 0.05
  outlier_neighbours: 10
  # drop points whose mean distance exceeds mean + ratio * stddev
  outlier_std_ratio: 2.0
  # rad; allowed deviation from plane_axis
  plane_angle: 0.35
  # expected plane normal (scene frame); zero = any
  plane_axis: [0.0, 0.0, 0.0]
  # m; RANSAC inlier threshold and the widest removal band
  plane_distance: 0.01
  # RANSAC iteration cap
  plane_iterations: 1000
  # a plane needs this fraction of the (voxelised) points to be removed
  plane_min_fraction: 0.1
  # The removal band adapts to the sensor: plane_noise_sigmas times the robust (MAD) standard
  # deviation of the inliers' residuals, within [plane_distance / 4, plane_distance]. 0 = always
  # plane_distance.
  plane_noise_sigmas: 4.0
  # also drop what lies behind the plane as seen from the sensor
  remove_below_plane: true
  # the workspace box, in `roi_frame`
  roi:
    # m
    center: [0.0, 0.0, 0.0]
    # full side lengths along the axes, m
    extents: [0.0, 0.0, 0.0]
    # columns = box axes (right-handed)
    rotation: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
  # Base: `roi` is in the robot base frame, placed by T_base_camera
  roi_frame: "camera"
  # With colours: two segments join across a smooth seam (join_smooth_seams) or as a container's
  # inside and outside (merge_containers) only when their mean chromaticities (r, g, b) / (r + g + b)
  # differ by at most this: touching parts of different colours are different objects; a segment
  # darker than 50 of 255 joins as without colour. 0: colour is ignored.
  seam_color_distance: 0.08
  # weight of distance in supervoxel growth
  spatial_importance: 1.0
  # A segment of two colours splits in two by its points' chromaticities when the two means differ
  # by more than seam_color_distance, each part has min_cluster_points, and the boundary between
  # them is a crease or a step (crease_angle, crease_fraction), not a print on one smooth surface.
  # Off by default: more objects found whole in physics piles, fewer picked in the pile clearing.
  split_colours: false
  # m; spacing of the supervoxel seeds (LCCP's paper: 3 cm)
  supervoxel_seed: 0.025
  # sensor position in the scene frame (camera origin)
  viewpoint: [0.0, 0.0, 0.0]
  # m; 0 keeps every point
  voxel_size: 0.005
# plan(): the supporting plane (a, b, c, d) in the camera frame, (a, b, c) away from the table, used
# as a collision obstacle; plan_scene() uses the plane segmentation found instead.
table_plane: [0.0, -0.4472135954999579, -0.8944271909999159, 0.5999999999999999]
# When the recognised template's grasps give no executable grasp, also try up to this many runner-up
# templates whose unexplained score is within recognition.unknown_threshold (the object fits them
# too), best score first. 0 = only the recognised template.
template_fallbacks: 2
# An unknown object: sample grasps on its own cloud (sample, the default: the cell is not stuck, and
# no other category's grasp is executed on it) or give no grasp (skip).
unknown_objects: "sample"
