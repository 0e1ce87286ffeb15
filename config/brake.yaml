# Spring-applied electromagnetic disc brake on the motor shaft (paper section 4, Table 2).
# Field names and meanings: prosthesis_sim/models/brake.py (BrakeParams). SI units.
# Defaults give a holding torque of 2.3625 N·m (ring-area model), Table 2 row 1's magnitude.
/**/brake:  # any namespace: the nodes run under /finger (or /fingerN)
  ros__parameters:
    r_int: 0.005                        # [m] Table 2 row 1
    r_out: 0.02                         # [m] Table 2 row 1
    friction_coefficient: 0.3           # [-] dry, catalogue range 0.2-0.4
    spring_stiffness: 150000.0          # [N/m] chosen: k*h = 562.5 N
    spring_gap: 0.00375                 # [m] spring deflection h with the discs touching
    engage_time: 0.02                   # [s] coil off -> 95 % clamp force (catalogue 15-30 ms)
    release_time: 0.04                  # [s] coil on -> zero clamp force (catalogue 25-70 ms)
    friction_faces: 1                   # paper Fig. 3: disc 2 against the rotor end face
    viscous_friction_coefficient: 0.05  # [s/m] f_vfr of the sliding term (assumed)
    torque_model: "ring"                # ring (uniform pressure, correct) | wear | paper (pi r dr, half)
    paper_pressure_friction: 300000.0   # [N/m^2] the paper's pi*p*f/3 behind Table 2
    magnet_force_ratio: 2.0             # [-] magnet pull at rated current / spring force (assumed)
    command_timeout: 0.1                # [s] no command for this long -> engage (fail-safe); 0 = off
