# State of the IK node's control loop, published once per control period on ik_status.

# What the loop is following.
uint8 MODE_IDLE = 0
uint8 MODE_POINT = 1
uint8 MODE_POSE = 2
uint8 MODE_PATH = 3

# Kuhn-Tucker case of a joint's last step (paper, Section 2).
uint8 CASE_FREE = 0       # both constraints inactive, Eq. (8)
uint8 CASE_VELOCITY = 1   # velocity bound active, Eq. (10)
uint8 CASE_POSITION = 2   # position bound active, Eq. (12)
uint8 CASE_BOTH = 3       # both bounds active, Eq. (14)
# Beyond the paper: the period's motion bound active where the acceleration window or a
# braking bound (before a position limit or the target) makes it tighter than the velocity limit.
uint8 CASE_ACCELERATION = 4

std_msgs/Header header
uint8 mode
float64 position_error       # m, tip to target after this period
float64 orientation_error    # rad, angle of the rotation error (0 when orientation is unused)
bool converged               # the stopping tolerance was reached in this period
uint32 iterations            # inner iterations spent in this period
bool backtracked             # a step was shortened so that the cost would not rise
float64 compute_time         # s spent by the solver on this period (path: when the path was solved)
string[] joint_names
uint8[] active_set           # one CASE_* per joint
uint32 path_index            # index of the path sample being tracked (MODE_PATH)
uint32 path_length           # number of samples of the current path (MODE_PATH)
string message               # why the last target was rejected or not reached, if it was
uint64 overruns              # control periods skipped since start-up: the loop was late

# The arm in the loop (parameter feedback: true): the measured joint state on joint_states.
uint8 FEEDBACK_OFF = 0        # feedback false: the node drives the arm it integrates
uint8 FEEDBACK_WAITING = 1    # no measured state with every joint of the chain yet: no command
uint8 FEEDBACK_TRACKING = 2   # commands follow the goal, within reach of the measured state
uint8 FEEDBACK_STALE = 3      # braking to rest, holding: no measured state for state_timeout,
                              # one farther past a limit than the commands, or commands beyond
                              # resync_tolerance of the newest until a newer one comes
uint8 feedback
float64 measured_age          # s (node clock) from the newest measured state's arrival to now
builtin_interfaces/Time measured_stamp   # header stamp of that measured state
float64 measured_gap          # rad: largest |command - measured state| before this period
uint32 resyncs                # starts again from the measured state (after the first start)
string[] resync_joints        # the joints that had left their command at the last resync
uint32 measured_rejected      # measured messages ignored since start-up (bad or out of order)
