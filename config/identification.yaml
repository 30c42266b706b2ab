# Identification experiment (issue 16): run the EXCITE law and record a bag, then
# estimate the rig's parameters from it:
#   pneumatic_experiment --scenario config/identification.yaml --controller EXCITE --bag runs/id1
#   pneumatic_identify runs/id1 --out rig.yaml
# The excitation (pneumatic_pwm_ctrl/core/laws/excitation.py) ignores the reference; the one
# below only satisfies the scenario format (the runner scores RMS against it).
/**:
  ros__parameters:
    scenario:
      name: identification
      description: identification excitation (EXCITE), charge/discharge, pulse trains, slow ramps
      kind: position
      duration: 60.0
      amplitude: 0.04
      reference: {kind: steps, levels: [0.0], hold: 1000.0}
    plant: {initial_position: 0.0}
