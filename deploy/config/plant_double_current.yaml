# A plant variation (docs/study.md, "plant variations"): the water current doubled (mean, oscillating
# amplitude and noise), the controllers not told.
plant:
  water:
    current:
      mean_mps: [0.06, 0.02, 0.0]
      amplitude_mps: [0.04, 0.04, 0.0]
      noise_sigma_mps: 0.02
