# Closed-loop regression thresholds: the one reviewed file. Change a number here only with the measurement
# that justifies it (command, value) in the commit message.
#
# Measured 2026-12-17 with `run_scenario(load(scenario), seed, [])` (the runs of tests/regression) for seeds
# 0 / 1 / 2 (each scenario's own disturbances: 1.5 deg steering bias, 5 % speed scale error, 0.2 m / 3 deg
# initial offset, 1 cm measurement noise, model error 1 / 5 / 3 cm and a 0.1 s steering lag; refined plans;
# IPOPT):
#   parallel         closed loop RMS 0.085 / 0.079 / 0.077 m, settled RMS 0.058 / 0.048 / 0.037 m, max 0.203 m,
#                    final <= 0.106 m / 0.72 deg, min clearance >= 0.287 m; replay leaves the map or jackknifes,
#                    RMS ratio replay / closed loop 7.2 / 7.1 / 8.8
#   perpendicular    closed loop RMS 0.066 / 0.068 / 0.070 m, settled 0.030 / 0.040 / 0.038 m, max 0.203 m,
#                    final <= 0.080 m / 0.61 deg, min clearance >= 1.16 m; replay jackknifes, ratio 8.2 / 7.2 / 7.0
#   bay_narrow_lane  closed loop RMS 0.069 / 0.072 / 0.074 m, settled 0.033 / 0.043 / 0.043 m, max 0.203 m,
#                    final <= 0.081 m / 0.87 deg, min clearance >= 0.188 m; replay jackknifes, ratio 7.0 / 5.8 / 6.0
#   three_point      (measured 2026-12-17, stop 11: forward gear, one cusp) closed loop RMS 0.125 / 0.139 / 0.128 m,
#                    settled 0.086 / 0.100 / 0.087 m, max 0.338 / 0.393 / 0.360 m, final <= 0.086 m / 0.28 deg,
#                    min clearance >= 0.129 m; replay jackknifes or collides, ratio 9.2 / 7.9 / 7.9 (21.8 / 18.9 /
#                    20.5 before the replay, which leaves its leg far from the cusp, was measured against the next
#                    leg once nearer it: the closed-loop figures did not change). Its errors
#                    are larger than the reverse-only scenarios': the 0.2 m initial offset grows to 0.34-0.39 m in the
#                    first 3 s of the forward pull (a trailer that follows the car can only be corrected through it)
#                    and the reverse turn into the bay runs at a 46 deg hitch, where the trailer lags the plan by up
#                    to 0.1 m.
#   car_park         (measured with the same runs on branch maps-compare, the perpendicular layout drawn as a
#                    map_server image plus two obstacles on top) closed loop RMS 0.066 / 0.068 / 0.070 m, settled
#                    0.030 / 0.040 / 0.038 m, max 0.200 / 0.200 / 0.203 m, final <= 0.080 m / 0.61 deg, min
#                    clearance >= 1.16 m; replay jackknifes, ratio 8.2 / 7.2 / 7.0 (rti within 0.1 mm of these);
#                    3-4 s a run
# Re-measured 2026-12-22 (stop 33) when the measurement became the sensors' (issue 27: the car's pose and a hitch-angle
# sensor with a constant 0.3 deg bias, the trailer's yaw the car's less the measured hitch) and the tracker's
# observer went on by default (steer bias, speed scale, both lengths and the sensor's bias), with the same runs
# (/tmp script: run_scenario(load(scenario), seed, []) for seeds 0 / 1 / 2):
#   parallel         RMS 0.084 / 0.074 / 0.073 m, settled 0.057 / 0.035 / 0.029 m, max 0.203 m, final <= 0.075 m /
#                    0.45 deg, min clearance >= 0.308 m, ratio 7.4 / 7.7 / 9.4
#   perpendicular    RMS 0.066 / 0.063 / 0.062 m, settled 0.032 / 0.026 / 0.016 m, final <= 0.084 m / 0.27 deg,
#                    min clearance >= 1.067 m, ratio 8.5 / 8.2 / 7.9 (car_park the same)
#   bay_narrow_lane  RMS 0.068 / 0.065 / 0.064 m, settled 0.033 / 0.028 / 0.015 m, final <= 0.086 m / 1.02 deg,
#                    min clearance >= 0.316 m, ratio 7.5 / 7.1 / 7.3 (garage the same, min clearance 0.195 m)
#   three_point      RMS 0.118 / 0.132 / 0.123 m, settled 0.073 / 0.088 / 0.079 m, max 0.339 / 0.394 / 0.361 m,
#                    final <= 0.053 m / 0.53 deg, min clearance >= 0.098 m, ratio 9.7 / 8.3 / 8.2
#   aisle_crossing   RMS 0.070 / 0.057 / 0.056 m, settled 0.048 / 0.021 / 0.011 m, final <= 0.078 m / 0.55 deg,
#                    min clearance >= 1.084 m, ratio 8.1 / 9.1 / 8.7
#   passing_car      RMS 0.059 / 0.061 / 0.058 m, settled 0.022 / 0.029 / 0.016 m, final <= 0.063 m / 0.69 deg,
#                    min clearance >= 1.058 m, ratio 9.5 / 8.2 / 8.4
# Every threshold still holds but aisle_crossing's settled RMS in seed 0: 0.048 m against 0.038 (0.053 m with the
# observer off: the sensor's 0.3 deg bias, which that run's short reverse leaves unlearnt, +0.02 deg estimated, puts
# the trailer a few centimetres to the side). Its threshold is the measured 0.048 m plus the file's 20 % margin;
# the others stay as they were. A calibration drive (stack-calibrate) learns the bias: see bench/results/geometry.md.
# Before model error and refinement (stop 8) parallel / perpendicular had RMS <= 0.063 / 0.060 m: the model
# error (the tracker computes its trailer's position with a hitch offset 5 cm off) and the refined plans' start
# from rest (the initial offset decays with distance travelled, and a plan that accelerates from rest covers less
# of it in the first seconds) raise the whole-run RMS; the settled figures show the tracking itself.
#   aisle_crossing   (measured 2026-12-17, stop 13: a pedestrian crosses behind the trailer; the tracker waits 4.7 s)
#                    closed loop RMS 0.061 / 0.060 / 0.062 m, settled 0.029 / 0.029 / 0.031 m, max 0.203 m, final
#                    <= 0.088 m / 0.65 deg, min clearance >= 1.089 m, closest to the pedestrian 0.557-0.599 m (the
#                    tracker keeps 0.5 m); the same with rti to 1 mm; replay jackknifes, ratio 9.2 / 8.6 / 7.8
#   passing_car      (same day: a car passes along the aisle; the tracker waits 3.7 s) closed loop RMS 0.061 / 0.067 /
#                    0.063 m, settled 0.026 / 0.043 / 0.030 m (rti the worse by 1 mm), max 0.203 m, final <= 0.087 m /
#                    1.24 deg, min clearance >= 1.074 m, closest to the car 0.557-0.606 m; replay jackknifes or hits
#                    the car, ratio 9.2 / 7.4 / 7.7
#   garage           (measured 2026-12-22, exact clearance rows: the trailer backed to 0.3 m from the garage's back
#                    wall) closed loop RMS 0.070 / 0.072 / 0.074 m, settled 0.034 / 0.043 / 0.043 m, max 0.200 /
#                    0.200 / 0.203 m, final <= 0.090 m / 1.04 deg (the model error's 8-9 cm: the tracker believes
#                    its trailer axle where it is not), min clearance >= 0.191 m; rti the same to 1 mm; replay
#                    jackknifes, ratio 7.4 / 6.5 / 6.3
# Moving obstacles: the closest approach must be at least the tracker's moving_clearance minus the issue's 5 cm.
# Margins: +20 % on the worst RMS and settled RMS, +0.03 m on the max (it is the 0.2 m initial offset itself,
# which the tracker can only shrink), the scenario's goal tolerance for the final pose, 80 % of the smallest
# ratio, and the drivable-plans issue's 5 cm for the minimum clearance (measured >= 0.188 m).
# Measured 2026-12-22 (stop 34) for truck_dock (issue 28: the EU semitrailer from the yard to a door between parked
# trailers, rig-scaled defaults) with the same runs (/tmp script: run_scenario(load(scenario), seed, []) for seeds
# 0 / 1 / 2, IPOPT and RTI alike within 7 mm): RMS 0.107 / 0.077 / 0.078 m, settled 0.094 / 0.058 / 0.059 m, max
# 0.249 / 0.268 / 0.242 m, final <= 0.162 m / 0.87 deg, min clearance 0.148 / 0.242 / 0.149 m (the issue's target is
# 0.10 m, held here); the replay collides, ratio 17.6 / 24.1 / 22.7. 15-20 s a run.
defaults:
  seeds: [0, 1, 2]
  min_clearance_m: 0.05
  moving_clearance_shortfall_m: 0.05
scenarios:
  parallel:
    rms_cross_track_max_m: 0.103
    rms_cross_track_settled_max_m: 0.070
    max_cross_track_max_m: 0.233
    ratio_open_over_closed_min: 5.6
  perpendicular:
    rms_cross_track_max_m: 0.084
    rms_cross_track_settled_max_m: 0.048
    max_cross_track_max_m: 0.233
    ratio_open_over_closed_min: 5.6
  bay_narrow_lane:
    rms_cross_track_max_m: 0.089
    rms_cross_track_settled_max_m: 0.052
    max_cross_track_max_m: 0.233
    ratio_open_over_closed_min: 4.6
  three_point:
    rms_cross_track_max_m: 0.167
    rms_cross_track_settled_max_m: 0.120
    max_cross_track_max_m: 0.423
    ratio_open_over_closed_min: 6.3
  car_park:
    rms_cross_track_max_m: 0.084
    rms_cross_track_settled_max_m: 0.048
    max_cross_track_max_m: 0.233
    ratio_open_over_closed_min: 5.6
  garage:
    rms_cross_track_max_m: 0.089
    rms_cross_track_settled_max_m: 0.052
    max_cross_track_max_m: 0.233
    ratio_open_over_closed_min: 5.0
  aisle_crossing:
    rms_cross_track_max_m: 0.075
    rms_cross_track_settled_max_m: 0.058  # 0.038 until the sensors of stop 33: see the header
    max_cross_track_max_m: 0.233
    ratio_open_over_closed_min: 6.2
  passing_car:
    rms_cross_track_max_m: 0.081
    rms_cross_track_settled_max_m: 0.052
    max_cross_track_max_m: 0.233
    ratio_open_over_closed_min: 5.9
  truck_dock:
    rms_cross_track_max_m: 0.129
    rms_cross_track_settled_max_m: 0.113
    max_cross_track_max_m: 0.308
    ratio_open_over_closed_min: 13.7
    min_clearance_m: 0.10
