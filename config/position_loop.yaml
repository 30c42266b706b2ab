# The single position loop (scripts/position_loop.sh): the paper's values.
# Load with: --ros-args --params-file config/position_loop.yaml
# Scenario-specific values (initial position, reference, masses) come from the
# `scenario` parameter (E1..E6 or a scenario YAML) that the script passes; keys
# given here override the scenario's. Every float is written with a decimal point
# (ROS parameter types are strict). Names, units and ranges: docs/GRAPH.md.
/**:
  ros__parameters:
    pwm.sample_period: 0.002      # s, 500 Hz control (Sec. V-A)
    pwm.period_slots: 5           # slots of the 10 ms PWM period

/**/plant_sim:
  ros__parameters:
    # Paper Table V (Airpel M16D100D cylinder, Matrix GNK821213C3K valves).
    plant.stroke: 0.1             # m
    plant.mass: 0.9               # kg
    plant.area_p: 1.814e-4        # m^2
    plant.area_n: 1.814e-4        # m^2
    plant.viscous: 50.0           # N s/m
    plant.polytropic: 1.2
    plant.temperature: 296.0      # K
    plant.supply_pressure: 3.0e+5 # Pa abs
    plant.exhaust_pressure: 1.0e+5 # Pa abs
    plant.opening_delay: 1.3e-3   # s
    plant.closing_delay: 2.0e-4   # s
    # Not in the paper: valve sonic conductance C and critical ratio b (ISO 6358)
    # are the datasheet-based defaults (~180 Nl/min); identify them on a real rig.
    plant.conductance_1: 5.0e-9   # m^3/(s Pa)
    plant.conductance_2: 5.0e-9
    plant.conductance_3: 5.0e-9
    plant.conductance_4: 5.0e-9
    plant.critical_ratio: 0.35

/**/position_controller:
  ros__parameters:
    # MBC gains, Sec. V-B: w_p = 60 rad/s, alpha = 0.1, beta_gm = 1.1, eta_p = 100 m/s^3.
    mbc.omega: 60.0
    mbc.alpha: 0.1
    mbc.beta_gm: 1.1
    mbc.eta: 100.0
    # SC baselines: thresholds tuned once on E1 (docs/reproduction.md).
    sc.epsilon: 3.0               # m/s^2, tuned once on E1: config/sc_thresholds.yaml
    sc.beta: 70.0                 # m/s^2, tuned once on E1: config/sc_thresholds.yaml
    sc.dwell: 0.04                # s
