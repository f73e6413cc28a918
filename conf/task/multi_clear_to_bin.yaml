# Several goals (docs/sequences.md): clear the table into the bin. "Everything" covers the four
# objects that are not the bin; each must end inside it.
name: multi_clear_to_bin
description: Clear four objects (apple, lemon, sponge, soap) into the bin.
objects:
  apple:
    role: manipulated
    shape: {kind: apple, radius: 0.036}
    color: [0.75, 0.08, 0.07]
    mass: 0.16
    friction: 0.9
    rolling_friction: 0.003
    label: apple
    placement: {x: [0.3, 0.66], y: [-0.3, 0.3]}
  lemon:
    role: manipulated
    shape: {kind: ellipsoid, radii: [0.033, 0.025, 0.025]}
    color: [0.95, 0.85, 0.15]
    mass: 0.1
    rolling_friction: 0.003
    label: lemon
    placement: {x: [0.3, 0.66], y: [-0.3, 0.3]}
  sponge:
    role: manipulated
    shape: {kind: box, size: [0.09, 0.06, 0.03], top_layer_height: 0.008, top_layer_color: [0.1, 0.55, 0.2]}
    color: [0.98, 0.85, 0.2]
    mass: 0.03
    friction: 1.0
    label: sponge
    placement: {x: [0.3, 0.66], y: [-0.3, 0.3]}
  soap:
    role: manipulated
    shape: {kind: box, size: [0.08, 0.05, 0.03]}
    color: [0.85, 0.9, 0.95]
    mass: 0.1
    label: soap
    placement: {x: [0.3, 0.66], y: [-0.3, 0.3]}
  bin:
    role: reference
    shape: {kind: open_box, size: [0.3, 0.24, 0.07], wall: 0.006, floor: 0.006}
    color: [0.3, 0.3, 0.32]
    mass: 0.8
    label: bin
    placement: {x: [0.5, 0.56], y: [-0.05, 0.05], yaw_deg: [-10, 10]}
keep_out: 0.025
instructions:
  - "clear the table into the bin"
  - "put everything in the bin"
goals:
  - {object: apple, relation: inside, reference: bin, region: {margin: 0.005}}
  - {object: lemon, relation: inside, reference: bin, region: {margin: 0.005}}
  - {object: sponge, relation: inside, reference: bin, region: {margin: 0.005}}
  - {object: soap, relation: inside, reference: bin, region: {margin: 0.005}}
success:
  fully_inside: true
  max_displacement: 0.005
  max_speed: 0.02
