# Apple-next-to-Bowl: the Apple-to-Bowl scene, the apple's footprint 0 to 4 cm from the bowl's.
# Part of the relations suite (docs/relations.md): one task per relation kind, judged by the
# kind's own success test. Units: metres, kilograms, degrees (keys ending in _deg).
name: apple_next_to_bowl
description: Put the apple next to the bowl (0 to 4 cm apart); a lemon and a cup are distractors.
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
      x: [0.35, 0.62]
      y: [-0.25, 0.25]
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
      x: [0.38, 0.62]
      y: [-0.25, 0.25]
      yaw_deg: [-180, 180]
  lemon:
    role: distractor
    shape:
      kind: ellipsoid
      radii: [0.035, 0.026, 0.026]
    color: [0.95, 0.85, 0.15]
    mass: 0.1
    rolling_friction: 0.003
    label: lemon
    synonyms: [citrus]
    placement:
      x: [0.33, 0.65]
      y: [-0.28, 0.28]
      yaw_deg: [-180, 180]
  cup:
    role: distractor
    shape: {kind: bowl, diameter: 0.08, height: 0.09, wall: 0.005, floor_diameter: 0.07}
    color: [0.15, 0.35, 0.8]
    mass: 0.25
    label: cup
    synonyms: [mug]
    placement:
      x: [0.33, 0.65]
      y: [-0.28, 0.28]
      yaw_deg: [-180, 180]
distractors: true
keep_out: 0.03
max_placement_tries: 200
instructions: ['put the {object} next to the {target}', 'place the {object} beside the {target}']
target: {object: apple, relation: next_to, reference: bowl}
success: {max_displacement: 0.005, max_speed: 0.02}
