# The teleoperation pair (scripts/teleop_pair.sh): the paper's values (Sec. V-C).
# Load with: --ros-args --params-file config/teleop_pair.yaml
# The script also passes scenario:=E7 (soft wall on the slave, 20 s pattern) and the
# seeds (master N, slave N + 1); keys given here override the scenario's. Every float
# has a decimal point (ROS parameter types are strict). Names, units, ranges:
# docs/GRAPH.md.
/**:
  ros__parameters:
    pwm.sample_period: 0.002      # s, 500 Hz (Sec. V-A)
    pwm.period_slots: 5           # 10 ms PWM period of the slave's MBC

/**/plant_sim:
  ros__parameters:
    # Paper Table V, both cylinders.
    plant.stroke: 0.1             # m
    plant.mass: 0.9               # kg
    plant.area_p: 1.814e-4        # m^2
    plant.area_n: 1.814e-4        # m^2
    plant.viscous: 50.0           # N s/m
    plant.supply_pressure: 3.0e+5 # Pa abs
    plant.exhaust_pressure: 1.0e+5 # Pa abs
    plant.opening_delay: 1.3e-3   # s
    plant.closing_delay: 2.0e-4   # s
    # Valve C and b are datasheet-based defaults: identify them on a real rig.
    plant.conductance_1: 5.0e-9   # m^3/(s Pa)
    plant.conductance_2: 5.0e-9
    plant.conductance_3: 5.0e-9
    plant.conductance_4: 5.0e-9
    plant.critical_ratio: 0.35

/slave/plant_sim:
  ros__parameters:
    plant.wall_enabled: true      # soft material 14.5 mm from the slave's zero
    plant.wall_position: 0.0145   # m

/master/force_controller:
  ros__parameters:
    # Sec. V-C: w_f = 50 rad/s, xi = 1, eps = 0.5 N, beta = 1.7 N, dwell 40 ms.
    force.omega: 50.0
    force.xi: 1.0
    force.epsilon: 0.5
    force.beta: 1.7
    force.dwell: 0.04
    force.filter_cutoff: 10.0     # Hz

/slave/position_controller:
  ros__parameters:
    # Sec. V-B gains.
    mbc.omega: 60.0
    mbc.alpha: 0.1
    mbc.beta_gm: 1.1
    mbc.eta: 100.0
