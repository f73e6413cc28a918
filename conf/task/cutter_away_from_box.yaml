# Cutter-away-from-Box: at least 10 cm between the footprints; the cutter starts near the box.
# Part of the relations suite (docs/relations.md): one task per relation kind, judged by the
# kind's own success test. Units: metres, kilograms, degrees (keys ending in _deg).
name: cutter_away_from_box
description: Move the cutter away from the box (at least 10 cm clear); tape and an eraser are distractors.
objects:
  cutter:
    role: manipulated
    shape: {kind: knife, length: 0.15, width: 0.025, height: 0.015, blade_length: 0.03}
    color: [0.95, 0.55, 0.05]
    mass: 0.08
    friction: 0.8
    label: cutter
    synonyms: [utility knife, box cutter, knife]
    placement:
      x: [0.35, 0.62]
      y: [-0.1, 0.1]
      yaw_deg: [-180, 180]
  box:
    role: reference
    shape:
      kind: open_box
      size: [0.26, 0.2, 0.07]
      wall: 0.005
      floor: 0.005
    color: [0.72, 0.55, 0.36]
    mass: 0.4
    friction: 0.8
    label: box
    synonyms: [cardboard box, carton]
    placement:
      x: [0.42, 0.6]
      y: [-0.2, 0.2]
      yaw_deg: [-30, 30]
  tape:
    role: distractor
    shape: {kind: cylinder, radius: 0.045, height: 0.05}
    color: [0.55, 0.55, 0.58]
    mass: 0.15
    label: tape
    synonyms: [tape roll]
    placement:
      x: [0.33, 0.66]
      y: [-0.28, 0.28]
  eraser:
    role: distractor
    shape:
      kind: box
      size: [0.06, 0.025, 0.015]
    color: [0.95, 0.55, 0.65]
    mass: 0.03
    label: eraser
    synonyms: [rubber]
    placement:
      x: [0.33, 0.66]
      y: [-0.28, 0.28]
      yaw_deg: [-180, 180]
distractors: true
keep_out: 0.03
max_placement_tries: 200
instructions: ['move the {object} away from the {target}', 'put the {object} far from the {target}']
target: {object: cutter, relation: away_from, reference: box}
success: {max_displacement: 0.005, max_speed: 0.02}
