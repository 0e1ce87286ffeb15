# Finger side (node phalanx_dynamics): prosthesis_sim.models.kinematics.FingerParams, SI units.
# Transmission shared with stepper_driver: x_drive = pulley_radius * theta / gear_ratio.
# With these values d(theta_motor)/dx_tip ~ 200 rad/m at rest (q1 = 20 deg) and ~ 410 rad/m at contact
# with the default cylinder (q1 ~ 39 deg): a NEMA 17 at 0.2 N*m pushes ~ 80 N at the fingertip, 0.4 N*m ~ 160 N.
/**:
  ros__parameters:
    gear_ratio: 50.0
    pulley_radius: 0.006
/**/phalanx_dynamics:  # any namespace: the nodes run under /finger (or /fingerN)
  ros__parameters:
    joint_names: ["mcp", "pip", "dip"]
    link_lengths: [0.045, 0.025, 0.020]
    link_masses: [0.012, 0.007, 0.005]
    initial_angles: [0.3490658503988659, 0.3490658503988659, 0.3490658503988659]   # 20 deg each
    joint_lower: [0.0, 0.0, 0.0]
    joint_upper: [1.5707963267948966, 1.8325957145940461, 1.4835298641951802]    # 90, 105, 85 deg
    coupling_ratios: [1.0, 1.0, 0.75]
    crank_radius: 0.010
    rod_stiffness: 1000000.0
    rod_damping: 20.0
    return_spring_stiffness: [0.02, 0.01, 0.005]
    return_spring_preload: [0.02, 0.01, 0.005]
    joint_damping: [0.0002, 0.0001, 0.0001]
    joint_friction: [0.002, 0.001, 0.001]
    friction_velocity: 0.05
    gravity: [0.0, 0.0, 0.0]
    pad_radius: 0.008
    object: rigid_padded
    # object_position: [x, y, z]   # overrides the preset's place (palm frame, m)
    substep: 0.0001
