"""Every tolerance and default of the planner, in one place (SI units)."""

from __future__ import annotations

import os

GRAVITY = 9.81  # [m/s^2]
WATER_KINEMATIC_VISCOSITY = 1.004e-6  # [m^2/s], water at 20 degC
# the physical range of inputs, shared by the planner's checks and the API schema
MIN_LENGTH = 1e-3  # [m] smallest container radius, fill height and height
MIN_GRAVITY = 0.1  # [m/s^2] (Pluto's surface: 0.62)
MIN_OMEGA = 0.01  # [rad/s] slowest mode a shaper is designed for (a 628 s period)
MIN_VIBRATION = 1e-3  # smallest tolerable vibration of an EI shaper (use ZVD/ZVDD below it)
MIN_ANGULAR_VELOCITY = 1e-3  # [rad/s] slowest yaw rate ZV2lin is designed for
CUSTOM_JERK_LIMIT = 50.0  # [rad/s^3] of a request's own robot that gives none
CONTAINER_HEIGHT = 0.25  # [m] wall height of a container whose request gives none (seed 000 cup)

RESIDUAL_WINDOW = 5.0  # [s] residual sway: largest angle in this window after the motion ends
SIM_RTOL = 1e-9  # relative tolerance of the pendulum integrator
SIM_ATOL = 1e-11  # absolute tolerance of the pendulum integrator
SIM_SUBSTEPS = 4  # RK4 steps per sample of the compiled pendulum simulation (planner.pendulum)
SIM_CHUNK = 256  # samples per call of its compiled loop

EI_VIBRATION = 0.05  # tolerable vibration V of the EI shapers (5 %)
ZV2LIN_MAX_PERIODS = 100  # pendulum periods over the yaw that ZV2lin's design simulates, at most

# NLP (seed 000 eq. 19)
ACCEL_WEIGHT = 1e-4  # w_a of the objective [s / (rad/s^2)^2 s]
FLOOR_Z = (
    0.0  # [m] the plane the robot base and the obstacles stand on (seed 000's obstacle from z = 0)
)
CLEARANCE_MARGIN = 0.01  # [m] required clearance between robot and obstacle capsules in the NLP
TILT_TOLERANCE_DEG = 1.0  # [deg] container axis off the world z axis
TILT_NLP_FRACTION = 0.9  # the NLP holds the tilt at samples to this fraction of the tolerance
SAMPLES_PER_SEGMENT = 6  # collision / tilt samples per spline segment inside the NLP
COARSE_SAMPLES_PER_SEGMENT = 2  # the same in the NLP solved first from a guess (staged solve)
SAME_OPTIMUM_TOL = 1e-6  # two NLP solutions this close (scaled variables) are one optimum
VELOCITY_PIECES = 2  # Bernstein subdivisions of each segment's velocity (sound bound)
SEGMENTS = 6
MORE_SEGMENTS = (8, 10)  # tried in turn when no guess gives a verified motion on the robot's
# default segments and the request leaves them to the planner (planner.pipeline.candidates)
REFINE_SEGMENTS = 8  # a request that leaves its segments to the planner, with obstacles in
# reach: its fastest verified candidate on fewer segments is solved again on this many, from
# its own spline split exactly (the reference case: 2.883 s on 6 segments, 2.691 s refined to 8,
# 47 IPOPT iterations, 0.22 s; the plain 8-segment solve from the guesses misses 3 of the 40
# scenes of bench/scenes.py random that 6 segments plan: 37 verified, median 6.1 s; method
# "none" refines, planner.pipeline.methods)
REFINE_TIME_FACTOR = 1.0  # the refinement may take this x the solve before it ...
REFINE_TIME_MIN = 1.0  # [s] ... and at least this long, then its solves stop (a near repeat's
# refinement, after a warm start of 5 iterations: 0.39 s, and once stopped at 0.5 s)
NLP_CACHE_SIZE = 12  # built NLPs kept per process (server and each worker), LRU evicted;
# bench/nlp_memory.py: 25-280 MB each (6 segments, 1 post: 106 MB; the pendulum NLP 283 MB)
NLP_CACHE_BYTES = 1.0e9  # ... and at most this many bytes of them (BuiltNLP.memory_estimate)
NLP_BYTES_PER_INSTRUCTION = 45.0  # bench/nlp_memory.py: resident bytes an instruction
IPOPT_MAX_ITER = 300
APPROX_HESSIAN_MAX_ITER = 60  # then the exact Hessian finishes (BuiltNLP.solve)
IPOPT_TOL = 1e-6
SOLVE_FEASIBILITY_TOL = 1e-6  # largest constraint violation accepted from IPOPT
SALVAGE_VIOLATION = 1e-3  # and from an unconverged iterate made consistent (BuiltNLP.salvaged):
# 1 mm of the 10 mm clearance margin; the dense check judges the motion either way
WARM_MAX_ITER = 30  # IPOPT iterations of a near repeat's warm start, then from its knots alone
WARM_BOUND_PUSH = 1e-6  # and how far it pushes that solution off its bounds
WARM_EXACT_MIN_JOINTS = 7  # a warm start of an arm with this many joints or more uses the exact
# Hessian from its first iteration (BuiltNLP.solve): the Panda's near repeats took 20-45 IPOPT
# iterations with the approximate one (it leaves out the clearance rows' curvature), 4-12 with
# the exact; the PA10's and the UR5's took as many or more with it (5-29, one UR5 repeat 64
# against 5), each iteration dearer

# verification on a dense grid
VERIFY_DT = 1e-3  # [s]
LIMIT_TOL = 1e-6  # relative slack for velocity and jerk limits in verification
POSITION_TOL = 1e-6  # [rad]
TILT_VERIFY_SLACK_DEG = 1e-3  # [deg] numerical slack on the tilt tolerance in verification

NLP_TIGHTEN_ATTEMPTS = 2  # re-solves of an NLP solution whose path fails between its samples
TIGHTEN_TILT = 0.98  # ... with the tilt held so that the dense tilt lands at this fraction of
# the tolerance (scaled by its overshoot)
SHAPED_CANDIDATES = 3  # NLP local optima that are post-shaped; the fastest final motion wins
SAMPLE_PERIOD = 0.01  # [s] of a returned trajectory
DEADLINE = 10.0  # [s] per request
ANSWER_RESERVE = 0.5  # [s] of a server's deadline kept for the last checks and the answer:
# its plan's own work must end this much before (bench/concurrent_plans.py)
MAX_DEADLINE = 120.0  # [s] the longest deadline a request may ask for; also IPOPT's own wall-time
# cap, a backstop only: a solve stops at its request's deadline (nlp.DeadlineCallback)
GUESS_GRACE_FACTOR = 4.0  # once a guess has won a round, the others go on this x its time ...
GUESS_GRACE_MIN = 0.3  # [s] ... and at least this long, then stop (planner.runtime.race);
# bench/scenes.py random, 2026-12-25, one hour: 1.0 s -> 0.3 s took the median plan 5.6 ->
# 3.7 s with every motion the same (a factor of 2 as well: 3.6 s, scene 13 7.9 % slower)
GUESS_PROCESSES = min(4, os.cpu_count() or 1)  # worker processes that solve a plan's guesses
# side by side (planner.workers): one per core, at most 4 (the reference case has 3 guesses)
LIBRARY_SIZE = 64  # solved plans kept per process for near repeats (planner.library), LRU
LIBRARY_JOINT_RADIUS = 0.05  # [rad] a plan warm-starts from a kept one whose start and goal are
# this near on every joint (5 cm at 1 m of reach)
LIBRARY_SLOWER = 0.01  # a near repeat this much slower does not replace the kept plan
SHAPE_RETIME_WARM_ITERATIONS = 6  # fixed-point iterations from a nearby plan's stretch, at most

# slosh-aware methods (issue 6)
RESIDUAL_TOLERANCE_DEG = 0.1  # [deg] largest residual sway the "nlp" and "dp" methods accept
DP_DT = 0.016  # [s] step of the dynamic program (seed 002 sampled its robot at 16 ms)
DP_STEP_MULTIPLE = 25  # the number of steps is a multiple of this (few cached builds)
DP_TERMINAL_WEIGHT = 1e4  # p of seed 002 eq. 29, per terminal error in units of its tolerance
DP_MAX_ITER = 60  # linearise / recurse / roll out, at most
DP_LINE_SEARCH = 14  # roll-outs of a line search, at most (its step halved each time)
DP_THREADS = min(2, os.cpu_count() or 1)  # threads of the DP's linearisation over its steps
# (CasADi map): the server's guess processes are idle while a plan's suppression runs
DP_RTOL = 1e-5  # the recursion has converged when the cost falls by less than this fraction
DP_LIMIT_WEIGHT = 1e4  # penalty on joint velocity and jerk ratios beyond the margins below
DP_VELOCITY_MARGIN = 0.98  # the DP holds |q'| / limit below this at its steps
DP_JERK_MARGIN = 0.93  # and |q'''| / limit below this (the jerk varies within a step)
DP_MIN_RATE = 0.05  # s' never falls below this: the path is never run backwards
DP_HORIZONS = 8  # horizons tried by "dp": the NLP duration plus 1..8 quarter periods
SWAY_SEGMENTS = 10  # "nlp" plans at least this many segments (6 cannot shape the sway well)
SWAY_PEAK_DEG = 10.0  # [deg] "nlp" default bound on each sway component in transit, where the
# linear pendulum inside the NLP stays accurate
SWAY_MODEL_FRACTION = 0.5  # the NLP's model must end within this fraction of the tolerance
SWAY_ACCEPT_FRACTION = 0.6  # corrections stop once the simulated residual is below this fraction
SWAY_CORRECTIONS = 3  # re-solves with the model's end state corrected by the simulator's
SWAY_RETRY_SLOWDOWN = 1.3  # "nlp" solves again from the plain motion this much slower if it fails
SWAY_START_ITERATIONS = 200  # IPOPT iterations, at most, of the first start of "nlp"'s first
# solve (then the next start gets the time left): a count, not seconds, so that the plan does not
# depend on the machine's load (the first starts that converge take 72-152 iterations, the
# robust seed cup's 123-152 at 55-65 ms each; a 10 s budget stopped it on a loaded machine)
# ... and at most this fraction of the time left: the first start is the one that converges,
# as a rule (the reference case's in 96 iterations, 3.7-3.9 s; with half of a 10 s deadline's
# time left it was stopped short, and the plan was a 504)
SWAY_FIRST_SHARE = 2 / 3
SWAY_FALLBACK_CANDIDATES = 2  # "nlp" runs on up to this many more candidates while none verified
SWAY_SIM_DT = 0.005  # [s] grid of the simulation that gives those corrections

# re-timing of the unshaped motion when its shaping exceeds a limit (pipeline.retime_for_shaping)
SHAPED_LIMIT_STEP = 0.05  # [rad] a shaped path out of a joint's range: the NLP path re-solved
# with that joint's bound this far inside its own extreme (planner.pipeline.method_shape)
SHAPE_RETIME_ITERATIONS = 25  # fixed-point iterations, at most
SHAPE_RETIME_STALL = 6  # ... ended once this many in a row found no faster verified motion
SHAPE_RETIME_GAIN = 0.5  # fraction of the log headroom (or excess) of its shaped window that an
# unshaped sample takes in one iteration, once a verified motion is found
SHAPE_RETIME_MIN = 0.8  # the unshaped motion runs at most 1 / this faster than the NLP's
SHAPE_RETIME_MARGIN = 0.002  # excess aimed below the limits
SHAPE_RETIME_FINISH = 0.03  # an iterate this close to the limits is finished uniformly
SHAPE_RETIME_SMOOTHING = 0.1  # [s] box filter of the step and of the stretch
SHAPE_RETIME_RESIDUAL_GROWTH = 1.25  # a faster re-timing may leave this much more residual sway
SHAPE_TIMING_STEP = 0.03  # [s] largest grid step of the shaped re-timing NLP (planner.shapetime);
# bench/methods.py at 0.02 / 0.025 / 0.03 / 0.035: its solves 2.9 / 1.6 / 1.3 / 1.2 s and its motion
# 3.670 / 3.690 / 3.680 / 3.700 s on the reference case (pendulum, ZVD); eight random scenes of
# bench/scenes.py: 28.7 / 14.5 (0.03) / 10.2 s (0.035) of its solves, the motions 0-1 % longer
SHAPE_TIMING_STEP_MULTIPLE = 25  # its number of steps is a multiple of this (few cached builds)
SHAPE_TIMING_CACHE_SIZE = 4  # re-timing NLPs kept per process, least recently used evicted;
# bench/nlp_memory.py: 150-330 MB each with its warm variant (the reference case's 200 MB)
SHAPE_TIMING_CACHE_BYTES = 8.0e8  # ... and at most this many bytes of them (memory_estimate)
SHAPE_TIMING_BYTES_PER_INSTRUCTION = 110.0  # bench/nlp_memory.py: resident bytes an instruction
SHAPE_TIMING_QUICK_BYTES = 1.2e7  # [B] a quick re-timing build's estimate (its functions not
SHAPE_TIMING_QUICK_BYTES_PER_STEP = 1.4e5  # expanded, so not counted by instruction): this
# plus this a grid step; resident growth with its warm variant, a fresh process each
# (scratch, 2026-12-24): 33, 37, 54 MB on 150, 175, 300 steps; instructions would give 0.2 MB
DP_MODEL_CACHE_SIZE = 16  # compiled DP steps kept per process (planner.retime), LRU evicted: one
# per structure (robot, segments, band pendulums), mapped over each horizon's steps when used
# (bench/nlp_memory.py: +0-1 MB resident each, 6 segments, 0 or 2 band pendulums)
DP_MODEL_BYTES = 2.0e6  # ... so they may hold DP_MODEL_CACHE_SIZE x this [B]
PROCESS_WORKING_BYTES = 3.0e8  # [B] what a process may hold beyond its caches' byte budgets (the
# interpreter and its libraries, a solve's working memory, heap not given back): past that, at the
# end of a plan (server) or a solve (worker), its caches evict their least recently used builds
# (planner.runtime.Runtime.fit), and a worker still past it is replaced (bench/soak.py: without
# this the server rose 189 MB and each worker 313-321 MB past its caches' budget in 30 minutes)
SHAPE_TIMING_MAX_ITER = 150  # IPOPT iterations of one of its solves
SHAPE_TIMING_MUMPS_ORDER = 6  # QAMD: it solves 2.3 x faster than with MUMPS's default ordering
SHAPE_TIMING_WARM_TOL = 1e-4  # IPOPT's tol of its warm-started solves (a near repeat): 6-17
# instead of 12-24 iterations on 12 seeded pendulum repeats of bench/latency.py's plan case, the
# same motion times on its 19.5 ms grid (a cold tol of 1e-4 lengthened 2 of 5 first plans 20 ms)
SHAPE_TIMING_SOLVE_BUDGET = 2.0  # [s] it is tried only with this much of the deadline left
SHAPE_TIMING_BUILD_BUDGET = 2.0  # [s] ... and this much more when it is not built yet (its
# quick build, planner.shapetime._Built: 0.26-0.57 s on 150-300 steps, bench/nlp_memory.py,
# 0.88 s for 300 steps inside a plan; twice that allowed for a busy second core)
MAX_UNIFORM_STRETCH = 2.0  # a shaped motion that needs a larger uniform slow-down is refused
SHAPED_SLOWDOWNS = (1.1, 1.2, 1.35, 1.5, 1.7, 2.0)  # tried when a shaping re-solve fails ...
SHAPED_SLOWDOWN_BISECTIONS = 2  # ... then the step to the first that passes halved this often

# spill check (planner/spill.py, issue 17)
SPILL_MARGIN = 0.003  # [m] the wave at the wall keeps this far below the rim
SPILL_MODES = 3  # sloshing modes of the multi-mode wave model (the 4th adds < 0.5 % of wave)
SPILL_ATTEMPTS = 3  # slower re-runs of a method whose motion would spill

# tilting compensation (suppression.tilt, planner/tilt.py)
TILT_FOLLOW_DEG = 1.0  # [deg] "nlp" with a tilt: the axis follows its pendulum at the samples
TILT_FOLLOW_ACCEPT = 1.15  # ... corrected until the simulated one is within this of it there
TILT_COMPENSATION_MAX_DEG = 30.0  # [deg] the compensating tilt saturates (smoothly) at this
TILT_GRID_DT = 0.02  # [s] grid of the jerk-bounded tilt's linear program (planner.tilt)
TILT_MAP_STEP = 0.05  # the tilt offset (sin of the angle) of its central-difference joint map
TILT_EXCESS_WEIGHT = 1e3  # ... where a cap is passed (soft caps), the excess's price
TILT_LIMIT_FRACTION = 0.95  # ... which plans the joints to this fraction of their limits
TILT_BOUNDED_ATTEMPTS = 4  # ... tightening a joint's cap by its excess after each dense check
TILT_RELATIVE_TARGET = 0.1  # the tilt aims to keep the liquid within this of its upright peak
TILT_SLOWDOWNS = (1.1, 1.2, 1.3, 1.4, 1.5)  # ... re-planning the motion this much slower
TILT_ATTEMPTS = 4  # re-plans, each slower, of a tilted motion that breaks a joint limit
TILT_MAX_SLOWDOWN = 1.5  # ... each at most this much slower than the one before

# robustness to frequency error (planner/band.py)
BAND_MARGIN = 0.05  # the default band: the motion's vertical-acceleration sweep, +-5 % wider
ROBUST_RESIDUAL = 0.05  # shaper "auto": the shortest shaper leaving at most 5 % over the band

# method "auto" (pipeline.run_auto): the methods it tries, in this order, as the deadline allows
AUTO_METHODS = ("shape", "nlp", "dp")
BAND_MODEL_FRACTION = 0.8  # "nlp" holds its linear band-end pendulums to this fraction of the
# allowance (no simulator correction for them; half, as the nominal gets, made the seed cup's
# banded NLP stall in IPOPT's inertia correction)

# motion laws without a robot (planner/motion, POST /v1/motion-laws)
MOTION_DT = 1e-3  # [s] the drive's sample period of a returned motion law
MOTION_MIN_STEP = 1e-6  # [m] successive stations closer than this are no move to plan (a
# 5e-324 m stroke underflowed the FIR chain's jerk to a division by zero)
MOTION_VELOCITY = 1.0  # [m/s] default path limits: seed 001 Fig. 5's double-S
MOTION_ACCELERATION = 2.0  # [m/s^2]
MOTION_JERK = 10.0  # [m/s^3]
MOTION_SETTLE_TOLERANCE = 1e-4  # [m] "in position": a motion's duration ends once it stays
# this close to its end point (an IIR filter's tail creeps on below it)
MOTION_TAIL_TOLERANCE = 1e-9  # an IIR tail is kept until this fraction of the move, then ends
IIR_TAU_PER_OMEGA = 3.0  # default tau of the IIR filters: 3 omega_n (seed 003 used 40-100 1/s,
# 2.5-5 omega_n of its containers)
MOTION_DURATION_TOLERANCE = 1e-3  # [s] a prescribed duration is met to this (seed 003 sec. 4)
MOTION_DURATION_ITERATIONS = 20  # IIR re-timings towards a prescribed duration, at most
MOTION_MAX_SAMPLES = 120_000  # samples of a motion law with its residual window (2 min at 1 ms),
# a bound on the work and on the response
