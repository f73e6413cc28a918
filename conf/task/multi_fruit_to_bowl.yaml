# Several goals (docs/sequences.md): all of a category into a container. "All the fruit" covers
# the apple and the lemon; the cup and the sponge are of other categories and must stay out of
# the bowl (success.exclusive). A trial succeeds when both fruit are in the bowl and nothing else.
name: multi_fruit_to_bowl
description: All the fruit (apple, lemon) into the bowl; the cup and the sponge must stay out.
objects:
  apple:
    role: manipulated
    shape: {kind: apple, radius: 0.038}
    color: [0.75, 0.08, 0.07]
    mass: 0.18
    friction: 0.9
    rolling_friction: 0.003
    label: apple
    placement: {x: [0.33, 0.45], y: [-0.28, 0.28]}
  lemon:
    role: manipulated
    shape: {kind: ellipsoid, radii: [0.035, 0.026, 0.026]}
    color: [0.95, 0.85, 0.15]
    mass: 0.1
    rolling_friction: 0.003
    label: lemon
    placement: {x: [0.33, 0.45], y: [-0.28, 0.28]}
  bowl:
    role: reference
    shape: {kind: bowl, diameter: 0.24, height: 0.06, wall: 0.006, floor_diameter: 0.17}
    color: [0.92, 0.92, 0.88]
    mass: 0.45
    label: bowl
    placement: {x: [0.52, 0.62], y: [-0.12, 0.12], yaw_deg: [-180, 180]}
  cup:
    role: distractor
    shape: {kind: bowl, diameter: 0.08, height: 0.09, wall: 0.005, floor_diameter: 0.07}
    color: [0.15, 0.35, 0.8]
    mass: 0.25
    label: cup
    placement: {x: [0.3, 0.66], y: [-0.3, 0.3]}
  sponge:
    role: distractor
    shape: {kind: box, size: [0.1, 0.07, 0.03], top_layer_height: 0.008, top_layer_color: [0.1, 0.55, 0.2]}
    color: [0.98, 0.85, 0.2]
    mass: 0.03
    friction: 1.0
    label: sponge
    placement: {x: [0.3, 0.66], y: [-0.3, 0.3]}
instructions:
  - "put all the fruit in the bowl"
  - "place every fruit into the bowl"
goals:
  - {object: apple, relation: inside, reference: bowl, region: {margin: 0.005}}
  - {object: lemon, relation: inside, reference: bowl, region: {margin: 0.005}}
success:
  fully_inside: true
  exclusive: true
  max_displacement: 0.005
  max_speed: 0.02
