# A plant variation (docs/study.md, "plant variations"): the rig with friction of the cables in the
# disks' holes (capstan law per hole, plant/plant_params.hpp). mu is assumed, not measured on this rig.
plant:
  cables:
    friction_enabled: true
    friction_coefficient: 0.15
