# ridesim /wheel/{fl,fr,rl,rr} of a vehicle with nonlinear suspension elements: Wheel plus the elements' forces
# ROS 2 .msg, CDR little-endian in MCAP; SI units, ISO 8855 axes (z up),
# displacements from static equilibrium. Field names and units as in the JSON encoding.
# Timestamp of the step, equal to the message log time (simulation start = 1 s)
builtin_interfaces/Time timestamp
# Wheel (unsprung mass) vertical displacement, positive up [m]
float64 hop_m
# Wheel vertical velocity [m/s]
float64 hop_rate_m_per_s
# Road height under the tire [m]
float64 road_m
# Body displacement above this corner, positive up [m]
float64 body_corner_m
# Suspension travel = body corner - wheel, positive = extension from static [m]
float64 suspension_travel_m
# Tire deflection change = road - wheel, positive = more compression than static [m]
float64 tire_deflection_m
# Total vertical tire load (static + dynamic), >= 0 with unilateral contact [N]
float64 tire_load_n
# Dynamic tire load = total - static [N]
float64 dynamic_load_n
# Damper force, positive opposing compression (only for a vehicle with nonlinear suspension elements) [N]
float64 damper_force_n
# Bump-stop force, >= 0, 0 until the compression from static exceeds the clearance (only with nonlinear elements) [N]
float64 bump_stop_force_n
# Rebound-stop force magnitude, >= 0 (only with nonlinear elements) [N]
float64 rebound_stop_force_n
# Whether the tire touches the road (total load > 0)
bool in_contact
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
