# Computed torque with model error (9.5.4) on the UR5: how the tracking error grows as the
# controller's model of the arm is wrong. The plant carries a payload at the end effector
# (robot.payload_mass) that the model lacks (controller.model_error.payload_mass, the same mass),
# and the model's masses are mass_scale × the plant's: the model is mass_scale × (arm + payload)
# − payload. With an exact model (payload 0, mass_scale 1) the error equation is
# ë + K_v ė + K_p e = 0 and the error is the integrator's alone. The error stays bounded: the PD
# part of the law absorbs what the model misses (9.5.3). A model heavier than the plant
# (mass_scale > 1) makes up for part of a missing payload.
#   trackctl sweep ur5_model_error --out runs/model_error
name: ur5_model_error
base: ur5_quintic_computed_torque   # its expect: bounds hold for the exact model only
unset: [expect]
overrides:
  output.rerun: false
grid:                               # 8 × 5 cases = 40 runs of the 3 s move
  controller.model_error.mass_scale: [0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 1.3, 1.5]  # model / plant [-]
cases:                              # the payload the plant carries and the model lacks [kg]
  - {robot.payload_mass: 0.0, controller.model_error.payload_mass: 0.0}
  - {robot.payload_mass: 0.5, controller.model_error.payload_mass: 0.5}
  - {robot.payload_mass: 1.0, controller.model_error.payload_mass: 1.0}
  - {robot.payload_mass: 2.0, controller.model_error.payload_mass: 2.0}
  - {robot.payload_mass: 4.0, controller.model_error.payload_mass: 4.0}
plot:
  metrics: [rms_error, ee_max_error]
  x: controller.model_error.mass_scale
  hue: robot.payload_mass
