# Several goals (docs/sequences.md): the stated order is infeasible. "Put the apple on the box,
# then the box on the tray": with the apple on its top the box cannot be picked by its top, so the
# box must move first; the sequence orders the goals itself (a goal's reference is in place first).
name: multi_order_infeasible
description: The apple on the box and the box on the tray, stated in an order that cannot work.
objects:
  apple:
    role: manipulated
    shape: {kind: apple, radius: 0.036}
    color: [0.75, 0.08, 0.07]
    mass: 0.16
    friction: 0.9
    rolling_friction: 0.003
    label: apple
    placement: {x: [0.3, 0.45], y: [-0.28, 0.28]}
  box:
    role: manipulated
    shape: {kind: box, size: [0.12, 0.12, 0.04]}
    color: [0.55, 0.4, 0.25]
    mass: 0.15
    label: box
    placement: {x: [0.35, 0.5], y: [0.05, 0.25], yaw_deg: [-30, 30]}
  tray:
    role: reference
    shape: {kind: open_box, size: [0.26, 0.22, 0.025], wall: 0.006, floor: 0.006}
    color: [0.25, 0.3, 0.35]
    mass: 0.5
    label: tray
    placement: {x: [0.5, 0.62], y: [-0.22, -0.1], yaw_deg: [-20, 20]}
instructions:
  - "put the apple on the box, then put the box on the tray"
  - "place the apple onto the box and then the box onto the tray"
goals:
  - object: apple
    relation: "on"
    reference: box
    region: {kind: box, center: [0, 0], half_extents: [0.06, 0.06], z_range: [0.02, 0.04]}
  - {object: box, relation: "on", reference: tray, region: {margin: 0.005}}
success:
  fully_inside: false
  on_height_tolerance: 0.015
  max_displacement: 0.005
  max_speed: 0.02
