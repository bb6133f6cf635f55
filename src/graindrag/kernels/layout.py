"""Row indices of the structure-of-arrays state shared by kernels and orchestration.

The grain state lives in a few 2D float64 arrays whose rows are contiguous per-particle
fields, so a kernel takes ``dyn[X]`` as a contiguous 1D view and a permutation touches every
field in one loop.
"""

# dyn: (N_DYN, N) dynamic state
X = 0
Y = 1
VX = 2
VY = 3
W = 4
N_DYN = 5

# prop: (N_PROP, N) per-grain constants
RAD = 0
INV_M = 1
INV_I = 2
N_PROP = 3

# g: (N, N_G) the engine's working copy, one 64-byte row per grain: dyn's rows then prop's.
# Inside one advance call the step loop works on g only (a grain's data is one cache line);
# dyn and prop are copied in at the start and out at the end.
G_X = 0
G_Y = 1
G_VX = 2
G_VY = 3
G_W = 4
G_R = 5
G_INV_M = 6
G_INV_I = 7
N_G = N_DYN + N_PROP

# frc: (N_FRC, N) force and torque on each grain (contacts only; gravity enters the kick)
FX = 0
FY = 1
TQ = 2
N_FRC = 3

# ist: intruder state (float64 vector)
I_X = 0
I_Y = 1
I_VX = 2
I_VY = 3
I_XREF = 4  # position when the intruder candidate list was built
I_YREF = 5
I_DISP0 = 6  # grains' max displacement (since the grain list build) at that moment
# rigid-body motion (kernels/motion.py), appended
I_ANGLE = 7  # rotation of the outline from its body frame, CCW (rad)
I_OMEGA = 8  # angular velocity (rad/s)
I_FX = 9  # contact force of the grains on the intruder at the current step (not summed)
I_FY = 10
I_TQ = 11  # contact torque about the reference point at the current step
I_ANCHOR_X = 12  # far end of the pulling spring (spring mode)
I_ANCHOR_Y = 13
N_IST = 14

# acc: intruder force accumulators, summed over the steps since the last reset
A_FX = 0  # total force exerted by the grains on the intruder
A_FY = 1
A_TQ = 2  # torque about the reference point (CCW > 0)
A_N = 3  # contact count
A_FX_TOP = 4  # contact point above the horizontal line through the reference point
A_FY_TOP = 5
A_N_TOP = 6
A_FX_BOT = 7
A_FY_BOT = 8
A_N_BOT = 9
A_STEPS = 10  # number of steps summed
N_ACC = 11

# per-face and per-angular-bin accumulators: (n, N_PROF) with columns
P_FX = 0
P_FY = 1
P_N = 2
N_PROF = 3

# stats: int64 counters
S_REBUILDS = 0
S_INTRUDER_REBUILDS = 1
S_CAPACITY = 2  # slots of the flat pair list (grows on overflow)
S_STEPS = 3
S_NM = 4  # moving grains (all of them unless the far field is frozen): memory rows [0, nm)
S_MOVING_SUM = 5  # sum over steps of the moving grains
S_WAKES = 6  # grains woken
S_FREEZES = 7  # grains frozen
S_FREEZE_CHECKS = 8
S_LAST_FREEZE = 9  # step (S_STEPS) of the last freeze check
S_WAKE_REBUILDS = 10  # rebuilds forced by wakes
N_STATS = 11

# fz: (N, N_FZ) frozen-far-field rows, permuted with the grain rows (kernels/farfield.py)
FZ_FLAG = 0  # 0 moving, 1 frozen, 2 frozen with its reference force pending, 3/4 transient
FZ_RX = 1  # reference net contact force (frozen)
FZ_RY = 2
FZ_S = 3  # load scale m g + sum of elastic contact forces when it froze
FZ_HX = 4  # held force: elastic forces of frozen neighbours and walls
FZ_HY = 5
FZ_PX = 6  # position at the last freeze check (mean speed)
FZ_PY = 7
N_FZ = 8

# diag: float64 diagnostics of a failure
D_STEP = 0  # step index within the advance call
D_I = 1  # grain id (original numbering)
D_J = 2  # other grain id, or -1 wall, -2 intruder, -3 - b further body b
D_VALUE = 3  # overlap / radius, or speed
N_DIAG = 4

# status codes returned by the stepper
OK = 0
OVERLAP_BLOWUP = 1
NONFINITE = 2
BODY_CONTACT = 3  # two bodies' bounding circles met (kernels/bodies.py)

# par: float64 run parameters of one system
PAR_DT = 0
PAR_G = 1
PAR_WIDTH = 2  # right wall at x = width (left wall at x = 0, floor at y = 0)
PAR_SKIN = 3
PAR_ISKIN = 4  # skin of the intruder candidate list
PAR_R_MAX = 5
PAR_IREACH = 6  # intruder bounding radius about its reference point
PAR_MAX_OVERLAP = 7  # blow-up threshold: overlap / radius of the smaller body
PAR_MAX_SPEED = 8  # blow-up threshold on grain speed (m/s)
PAR_FZ_RADIUS = 9  # frozen far field: no frozen grain within this distance of the intruder
PAR_FZ_SPEED = 10  # freeze below this speed
PAR_FZ_WAKE = 11  # wake when the net force departs by this fraction of the load scale
PAR_FZ_EVERY = 12  # steps between freeze checks
N_PAR = 13

# opt: int64 options of one system
OPT_CLAMP = 0  # 1: clamp attractive normal force at zero
OPT_FRICTION = 1  # tangential law: contact.COULOMB, contact.REGULARIZED or contact.SPRING
OPT_WALLS = 2  # 1: walls present
OPT_INTRUDER = 3  # 1: intruder present
OPT_FROZEN = 4  # 1: frozen far field (kernels/farfield.py)
OPT_ROLLING = 5  # rolling resistance: contact.ROLL_NONE, ROLL_SDS or ROLL_CONSTANT (SPRING only)
N_OPT = 6
