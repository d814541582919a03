# Computed torque with model error (9.5.4) on the UR5: how the tracking error grows as the
# controller's model of the arm is wrong. The plant carries an unmodelled payload at the end
# effector, and the model's link masses are scaled; with an exact model (payload 0, scale 1)
# the error equation is ë + K_v ė + K_p e = 0 and the error is the integrator's alone. The
# error stays bounded: the PD part of the law absorbs what the model misses (9.5.3). With a
# payload, a model heavier than the arm (mass_scale > 1) makes up for part of what it lacks.
#   trackctl sweep ur5_model_error --out runs/model_error
name: ur5_model_error
base: ur5_quintic_computed_torque   # its expect: bounds hold for the exact model only
unset: [expect]
overrides:
  output.rerun: false
grid:                               # 5 × 8 = 40 cases of the 3 s move
  controller.model_error.payload_mass: [0.0, 0.5, 1.0, 2.0, 4.0]     # [kg]
  controller.model_error.mass_scale: [0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 1.3, 1.5]  # model / plant [-]
plot:
  metrics: [rms_error, ee_max_error]
  x: controller.model_error.mass_scale
  hue: controller.model_error.payload_mass
