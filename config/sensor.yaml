# Fingertip force sensor (paper: sensors of 1-150 N suffice). Field names: prosthesis_sim/models/sensor.py
# (ForceSensorParams). SI units.
/**:  # shared with grasp_controller, which must know where a reading saturates
  ros__parameters:
    range_max: 150.0      # [N] paper: 150 N full scale
/**/force_sensor:  # any namespace: the nodes run under /finger (or /fingerN)
  ros__parameters:
    range_min: 1.0        # [N] paper: 1 N floor
    noise_std: 0.05       # [N] white noise (assumed)
    rate: 500.0           # [Hz] sample-and-hold rate of the electronics (assumed)
    bias: 0.0             # [N] offset
    resolution: 0.01      # [N] quantization step; 0 = off (about 14 bit over 150 N)
    time_constant: 0.002  # [s] first-order lag of the sensing element; 0 = none (assumed)
    seed: 0               # PCG64 seed of the noise
