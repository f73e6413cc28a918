# Several goals (docs/sequences.md): a swap that needs a buffer. The soap starts on the red
# coaster and the can on the blue one; each must end on the other's coaster. Neither goal can be
# met first (each coaster is taken by the other object), so one object goes to a free spot first.
name: multi_swap_coasters
description: Swap the soap and the can between the two coasters (a buffer spot is needed).
objects:
  soap:
    role: manipulated
    shape: {kind: box, size: [0.07, 0.05, 0.03]}
    color: [0.85, 0.9, 0.95]
    mass: 0.1
    label: soap
    placement: {x: [0.3, 0.32], y: [0.28, 0.3]}
  can:
    role: manipulated
    shape: {kind: cylinder, radius: 0.028, height: 0.07}
    color: [0.8, 0.5, 0.1]
    mass: 0.12
    label: can
    placement: {x: [0.3, 0.32], y: [-0.3, -0.28]}
  red_coaster:
    role: reference
    shape: {kind: box, size: [0.11, 0.11, 0.01]}
    color: [0.85, 0.15, 0.15]
    mass: 0.2
    label: red coaster
    placement: {x: [0.42, 0.6], y: [0.02, 0.22], yaw_deg: [-20, 20]}
  blue_coaster:
    role: reference
    shape: {kind: box, size: [0.11, 0.11, 0.01]}
    color: [0.15, 0.25, 0.85]
    mass: 0.2
    label: blue coaster
    placement: {x: [0.42, 0.6], y: [-0.22, -0.02], yaw_deg: [-20, 20]}
start_on: {soap: red_coaster, can: blue_coaster}
instructions:
  - "put the soap on the blue coaster and the can on the red coaster"
  - "place the can onto the red coaster and the soap onto the blue coaster"
goals:
  - object: soap
    relation: "on"
    reference: blue_coaster
    region: {kind: box, center: [0, 0], half_extents: [0.055, 0.055], z_range: [0.005, 0.02]}
  - object: can
    relation: "on"
    reference: red_coaster
    region: {kind: box, center: [0, 0], half_extents: [0.055, 0.055], z_range: [0.005, 0.02]}
success:
  fully_inside: false
  on_height_tolerance: 0.015
  max_displacement: 0.005
  max_speed: 0.02
