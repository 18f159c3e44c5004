# ridesim /body: the sprung mass at one step
# ROS 2 .msg, CDR little-endian in MCAP; SI units, ISO 8855 axes (z up),
# displacements from static equilibrium. Field names and units as in the JSON encoding.
# Timestamp of the step, equal to the message log time (simulation start = 1 s)
builtin_interfaces/Time timestamp
# Time since the start of the drive [s]
float64 t_s
# Distance travelled by the front axle since the start [m]
float64 distance_m
# Body heave at the centre of gravity, positive up [m]
float64 heave_m
# Body roll about +x, positive = left side up [rad]
float64 roll_rad
# Body pitch about +y, positive = nose down [rad]
float64 pitch_rad
# Heave velocity [m/s]
float64 heave_rate_m_per_s
# Roll rate [rad/s]
float64 roll_rate_rad_per_s
# Pitch rate [rad/s]
float64 pitch_rate_rad_per_s
# Heave acceleration (unweighted) [m/s^2]
float64 heave_acc_m_per_s2
# Roll acceleration [rad/s^2]
float64 roll_acc_rad_per_s2
# Pitch acceleration [rad/s^2]
float64 pitch_acc_rad_per_s2
# Heave acceleration weighted with the ISO 2631-1 Wk filter (vertical comfort) [m/s^2]
float64 heave_acc_wk_m_s2
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
