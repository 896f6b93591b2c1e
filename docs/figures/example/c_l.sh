# attune 0.1.0: cascade law tuned in the PX4 loop, requirement(s) lbw; model(s) data/pitch.toml
# PX4 parameters as of release 1.15; the loop was modelled with:
#   IMU_GYRO_CUTOFF = 40 Hz (default)
#   IMU_DGYRO_CUTOFF = 30 Hz (default)
#   IMU_GYRO_NF0_FRQ = 0 Hz (default)
#   IMU_GYRO_NF0_BW = 20 Hz (default)
#   IMU_GYRO_NF1_FRQ = 0 Hz (default)
#   IMU_GYRO_NF1_BW = 20 Hz (default)
#   IMU_GYRO_RATEMAX = 400 Hz (default)
#   IMU_INTEG_RATE = 200 Hz (default)
#   compute_delay_ms = 0 ms (default)
#   MC_PITCHRATE_MAX = 220 deg/s (default)
#   MC_PR_INT_LIM = 0.3 (default)
# pitch: J_S 0.78897, J_R 0.67513 (exact delay 0.67513), w_DRB 2.965 rad/s, w_T 3.379 rad/s, GM 20.4 dB, PM 86.5 deg, disk margin 1.63
param set MC_PITCH_P 3.312166
param set MC_PITCHRATE_P 0.1928185
param set MC_PITCHRATE_I 0.3858446
param set MC_PITCHRATE_D 0.005082899
param set MC_PITCHRATE_K 1.0
param set IMU_GYRO_CUTOFF 40.0
param set IMU_DGYRO_CUTOFF 30.0
param set IMU_GYRO_NF0_FRQ 0.0
param set IMU_GYRO_NF0_BW 20.0
param set IMU_GYRO_NF1_FRQ 0.0
param set IMU_GYRO_NF1_BW 20.0
param set IMU_GYRO_RATEMAX 400
param set IMU_INTEG_RATE 200
