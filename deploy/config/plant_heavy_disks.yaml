# A plant variation (docs/study.md, "plant variations"): the disks 30 % heavier than the rig's (PLA
# 1240 -> 1612 kg/m^3); the controllers' nominal model is not told.
plant:
  disks:
    density_kg_per_m3: 1612.0
