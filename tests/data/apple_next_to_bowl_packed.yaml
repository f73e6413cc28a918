# Apple-next-to-Bowl on a packed table: the bowl in the middle, eleven small cans and blocks
# in a ring about it, 3 cm from its rim, with one gap on its left (+y) that the apple fits
# with about 1 cm to spare: the only place next to the bowl it fits. A test of planning in
# clutter (docs/forecasting.md, "Free room in clutter"). Units: metres, degrees.
name: apple_next_to_bowl_packed
description: Put the apple next to the bowl; the bowl is ringed by cans and blocks with one gap.
objects:
  apple:
    role: manipulated
    shape: {kind: apple, radius: 0.04}
    color: [0.75, 0.08, 0.07]
    mass: 0.18
    friction: 0.9
    rolling_friction: 0.003
    label: apple
    synonyms: [red apple, fruit]
    placement:
      x: [0.27, 0.31]
      y: [-0.34, -0.28]
      yaw_deg: [-180, 180]
  bowl:
    role: reference
    shape: {kind: bowl, diameter: 0.16, height: 0.06, wall: 0.006, floor_diameter: 0.09}
    color: [0.92, 0.92, 0.88]
    mass: 0.35
    friction: 0.8
    label: bowl
    synonyms: [dish, basin]
    placement:
      x: [0.5, 0.5]
      y: [0.0, 0.0]
      yaw_deg: [0, 0]
  can:
    role: distractor
    shape: {kind: cylinder, radius: 0.022, height: 0.07}
    color: [0.15, 0.35, 0.8]
    mass: 0.12
    label: can
    placement:
      x: [0.6350, 0.6350]
      y: [0.0000, 0.0000]
      yaw_deg: [0, 0]
  block:
    role: distractor
    shape: {kind: box, size: [0.04, 0.04, 0.05]}
    color: [0.2, 0.6, 0.25]
    mass: 0.12
    label: block
    placement:
      x: [0.6169, 0.6169]
      y: [0.0675, 0.0675]
      yaw_deg: [30, 30]
  lemon_can:
    role: distractor
    shape: {kind: cylinder, radius: 0.022, height: 0.07}
    color: [0.95, 0.85, 0.15]
    mass: 0.12
    label: lemon can
    placement:
      x: [0.5634, 0.5634]
      y: [0.1192, 0.1192]
      yaw_deg: [62, 62]
  jar:
    role: distractor
    shape: {kind: cylinder, radius: 0.022, height: 0.07}
    color: [0.55, 0.3, 0.6]
    mass: 0.12
    label: jar
    placement:
      x: [0.4366, 0.4366]
      y: [0.1192, 0.1192]
      yaw_deg: [118, 118]
  orange_block:
    role: distractor
    shape: {kind: cylinder, radius: 0.022, height: 0.07}
    color: [0.9, 0.5, 0.1]
    mass: 0.12
    label: orange block
    placement:
      x: [0.3831, 0.3831]
      y: [0.0675, 0.0675]
      yaw_deg: [150, 150]
  tin:
    role: distractor
    shape: {kind: box, size: [0.04, 0.04, 0.05]}
    color: [0.3, 0.3, 0.32]
    mass: 0.12
    label: tin
    placement:
      x: [0.3650, 0.3650]
      y: [0.0000, 0.0000]
      yaw_deg: [180, 180]
  teal_can:
    role: distractor
    shape: {kind: cylinder, radius: 0.022, height: 0.07}
    color: [0.1, 0.6, 0.6]
    mass: 0.12
    label: teal can
    placement:
      x: [0.3831, 0.3831]
      y: [-0.0675, -0.0675]
      yaw_deg: [210, 210]
  pink_block:
    role: distractor
    shape: {kind: box, size: [0.04, 0.04, 0.05]}
    color: [0.8, 0.3, 0.4]
    mass: 0.12
    label: pink block
    placement:
      x: [0.4325, 0.4325]
      y: [-0.1169, -0.1169]
      yaw_deg: [240, 240]
  wood_block:
    role: distractor
    shape: {kind: cylinder, radius: 0.022, height: 0.07}
    color: [0.5, 0.4, 0.2]
    mass: 0.12
    label: wood block
    placement:
      x: [0.5000, 0.5000]
      y: [-0.1350, -0.1350]
      yaw_deg: [270, 270]
  blue_can:
    role: distractor
    shape: {kind: box, size: [0.04, 0.04, 0.05]}
    color: [0.2, 0.2, 0.7]
    mass: 0.12
    label: blue can
    placement:
      x: [0.5675, 0.5675]
      y: [-0.1169, -0.1169]
      yaw_deg: [300, 300]
  olive_block:
    role: distractor
    shape: {kind: cylinder, radius: 0.022, height: 0.07}
    color: [0.6, 0.6, 0.1]
    mass: 0.12
    label: olive block
    placement:
      x: [0.6169, 0.6169]
      y: [-0.0675, -0.0675]
      yaw_deg: [330, 330]
distractors: true
keep_out: 0.01
max_placement_tries: 200
instructions: ['put the {object} next to the {target}', 'place the {object} beside the {target}']
target: {object: apple, relation: next_to, reference: bowl}
success: {max_displacement: 0.005, max_speed: 0.02}
