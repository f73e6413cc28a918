# Several goals (docs/sequences.md): a three-block stack. The blue block stays; the red block goes
# on it, then the green block on the red one. The second instruction states the top goal first:
# the stack must still be built bottom up. Each goal's region is the top of the block below it
# (5 cm cubes, the block's frame at its centre).
name: multi_block_stack
description: Stack the red block on the blue block, then the green block on top.
objects:
  red:
    role: manipulated
    shape: {kind: box, size: [0.05, 0.05, 0.05]}
    color: [0.85, 0.1, 0.1]
    mass: 0.08
    label: red block
    placement: {x: [0.35, 0.6], y: [-0.25, 0.25]}
  green:
    role: manipulated
    shape: {kind: box, size: [0.05, 0.05, 0.05]}
    color: [0.1, 0.75, 0.15]
    mass: 0.08
    label: green block
    placement: {x: [0.35, 0.6], y: [-0.25, 0.25]}
  blue:
    role: reference
    shape: {kind: box, size: [0.05, 0.05, 0.05]}
    color: [0.1, 0.2, 0.85]
    mass: 0.08
    label: blue block
    placement: {x: [0.4, 0.55], y: [-0.15, 0.15]}
keep_out: 0.05
instructions:
  - "stack the red block on the blue block, then the green one on top"
  - "put the green block on the red block and the red block on the blue block"
goals:
  - object: red
    relation: "on"
    reference: blue
    region: {kind: box, center: [0, 0], half_extents: [0.025, 0.025], z_range: [0.025, 0.05]}
  - object: green
    relation: "on"
    reference: red
    region: {kind: box, center: [0, 0], half_extents: [0.025, 0.025], z_range: [0.025, 0.05]}
success:
  fully_inside: false
  on_height_tolerance: 0.015
  max_displacement: 0.005
  max_speed: 0.02
