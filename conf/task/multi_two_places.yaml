# Several goals (docs/sequences.md): the apple into the bowl and the sponge onto the tray, a lemon
# as a distractor. A trial succeeds when both goals hold at the end. Units: metres, kilograms.
name: multi_two_places
description: Two objects to two places - the apple into the bowl and the sponge onto the tray.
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
    placement: {x: [0.33, 0.45], y: [-0.28, 0.28]}
  sponge:
    role: manipulated
    shape: {kind: box, size: [0.1, 0.07, 0.03], top_layer_height: 0.008, top_layer_color: [0.1, 0.55, 0.2]}
    color: [0.98, 0.85, 0.2]
    mass: 0.03
    friction: 1.0
    label: sponge
    placement: {x: [0.33, 0.45], y: [-0.28, 0.28]}
  bowl:
    role: reference
    shape: {kind: bowl, diameter: 0.16, height: 0.06, wall: 0.006, floor_diameter: 0.09}
    color: [0.92, 0.92, 0.88]
    mass: 0.35
    label: bowl
    placement: {x: [0.5, 0.64], y: [0.05, 0.25], yaw_deg: [-180, 180]}
  tray:
    role: reference
    shape: {kind: open_box, size: [0.28, 0.2, 0.025], wall: 0.006, floor: 0.006}
    color: [0.25, 0.3, 0.35]
    mass: 0.5
    label: tray
    placement: {x: [0.5, 0.62], y: [-0.25, -0.12], yaw_deg: [-20, 20]}
  lemon:
    role: distractor
    shape: {kind: ellipsoid, radii: [0.035, 0.026, 0.026]}
    color: [0.95, 0.85, 0.15]
    mass: 0.1
    rolling_friction: 0.003
    label: lemon
    placement: {x: [0.3, 0.66], y: [-0.3, 0.3]}
instructions:
  - "put the apple in the bowl and the sponge on the tray"
  - "place the sponge onto the tray, then put the apple into the bowl"
goals:
  - {object: apple, relation: inside, reference: bowl, region: {margin: 0.005}}
  - {object: sponge, relation: "on", reference: tray, region: {margin: 0.005}}
success:
  fully_inside: true
  max_displacement: 0.005
  max_speed: 0.02
