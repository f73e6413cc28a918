# Cutter-to-Box (the paper's first task): put a utility knife (~15 x 2.5 x 1.5 cm) into an open
# cardboard box, with a roll of tape and an eraser as distractors. Units: metres, kilograms,
# degrees (keys ending in _deg). See docs/tasks.md for every field.
name: cutter_to_box
description: Put the utility knife into the open cardboard box; a tape roll and an eraser are distractors.
objects:
  cutter:
    role: manipulated
    shape: {kind: knife, length: 0.15, width: 0.025, height: 0.015, blade_length: 0.03}
    color: [0.95, 0.55, 0.05]
    mass: 0.08
    friction: 0.8
    label: cutter
    synonyms: [utility knife, box cutter, knife]
    placement: {x: [0.36, 0.62], y: [-0.25, 0.25], yaw_deg: [-180, 180]}
  box:
    role: reference
    shape: {kind: open_box, size: [0.26, 0.2, 0.07], wall: 0.005, floor: 0.005}
    color: [0.72, 0.55, 0.36]
    mass: 0.4
    friction: 0.8
    label: box
    synonyms: [cardboard box, carton]
    placement: {x: [0.42, 0.6], y: [-0.2, 0.2], yaw_deg: [-30, 30]}
  tape:
    role: distractor
    shape: {kind: cylinder, radius: 0.045, height: 0.05}
    color: [0.55, 0.55, 0.58]
    mass: 0.15
    label: tape
    synonyms: [tape roll]
    placement: {x: [0.33, 0.66], y: [-0.28, 0.28]}
  eraser:
    role: distractor
    shape: {kind: box, size: [0.06, 0.025, 0.015]}
    color: [0.95, 0.55, 0.65]
    mass: 0.03
    label: eraser
    synonyms: [rubber]
    placement: {x: [0.33, 0.66], y: [-0.28, 0.28], yaw_deg: [-180, 180]}
distractors: true
keep_out: 0.03
max_placement_tries: 200
instructions:
  - "put the {object} in the {target}"
  - "place the {object} into the {target}"
  - "move the {object} into the {target}"
  - "put the {object} into the {target}"
target:
  object: cutter
  relation: inside
  reference: box
  region: {margin: 0.005}
success:
  fully_inside: true
  max_displacement: 0.005
  max_speed: 0.02
