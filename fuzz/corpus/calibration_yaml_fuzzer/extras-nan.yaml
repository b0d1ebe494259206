format: touchcal-calibration/1
method: closed-form
status: "closed-form (refinement did not converge: x)"
variance_factor: .nan
transforms:
  - {parent: ECM_tip, child: camera, xyz: [0.0, 0.0, 0.05], quat_xyzw: [0.0, 0.0, 0.0, 1.0],
     covariance: [1e-6, 0, 0, 0, 0, 0,  0, 1e-6, 0, 0, 0, 0,  0, 0, 1e-6, 0, 0, 0,
                  0, 0, 0, 1e-4, 0, 0,  0, 0, 0, 0, 1e-4, 0,  0, 0, 0, 0, 0, 1e-4]}
relative_transforms:
  - {parent: PSM1, child: PSM2, xyz: [0.3, 0.0, 0.0], quat_xyzw: [0.0, 1.0, 0.0, 0.0]}
solver_iterations: 7
solver_seconds: 0.25
residuals:
  - {name: touch, unit: mm, count: 27, rms: .nan, chi2: .inf, variance_factor: -.inf}
outliers:
  - {group: touch, what: "PSM1 dot 3", normalized_residual: 6.1}
warnings:
  - "view 4: marker not found, skipped"
  - yes
dot_corrections:
  - {id: 0, xyz: [1.0e-05, -2.0e-05, 0.0]}
unknown_key: {a: [1, 2]}
