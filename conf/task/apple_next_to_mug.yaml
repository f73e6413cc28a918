# Apple-next-to-Mug: put the apple next to a mug with a handle, a mesh made by the project itself
# (python -m fgs_sim.household conf/task/meshes). The mug collides as a V-HACD decomposition
# (collision auto finds it concave), so the hole of its handle is free space; its footprint
# follows the handle. A toy car made of primitives (a compound shape) is a distractor.
# Units: metres, kilograms, degrees. See docs/tasks.md.
name: apple_next_to_mug
description: Put the apple next to the mug (0 to 4 cm apart); a lemon and a toy car are distractors.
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
    placement: {x: [0.35, 0.62], y: [-0.25, 0.25], yaw_deg: [-180, 180]}
  mug:
    role: reference
    shape:
      kind: mesh
      file: meshes/mug.obj
      interior: {kind: cylinder, radius: 0.035, z_floor: 0.008, z_rim: 0.095}   # the mesh's own coordinates
    color: [0.15, 0.35, 0.8]
    mass: 0.3
    label: mug
    synonyms: [cup]
    placement: {x: [0.4, 0.6], y: [-0.2, 0.2], yaw_deg: [-180, 180]}
  lemon:
    role: distractor
    shape: {kind: ellipsoid, radii: [0.035, 0.026, 0.026]}
    color: [0.95, 0.85, 0.15]
    mass: 0.1
    rolling_friction: 0.003
    label: lemon
    synonyms: [citrus]
    placement: {x: [0.33, 0.65], y: [-0.28, 0.28], yaw_deg: [-180, 180]}
  car:
    role: distractor
    shape:
      kind: compound
      parts:
        - {kind: box, size: [0.11, 0.05, 0.02], pos: [0, 0, 0.022]}
        - {kind: box, size: [0.05, 0.044, 0.02], pos: [-0.01, 0, 0.042], color: [0.6, 0.8, 0.95]}
        - {kind: cylinder, radius: 0.014, height: 0.01, pos: [0.035, 0.03, 0.014], rpy_deg: [90, 0, 0], color: [0.1, 0.1, 0.1]}
        - {kind: cylinder, radius: 0.014, height: 0.01, pos: [0.035, -0.03, 0.014], rpy_deg: [90, 0, 0], color: [0.1, 0.1, 0.1]}
        - {kind: cylinder, radius: 0.014, height: 0.01, pos: [-0.035, 0.03, 0.014], rpy_deg: [90, 0, 0], color: [0.1, 0.1, 0.1]}
        - {kind: cylinder, radius: 0.014, height: 0.01, pos: [-0.035, -0.03, 0.014], rpy_deg: [90, 0, 0], color: [0.1, 0.1, 0.1]}
    color: [0.85, 0.15, 0.15]
    mass: 0.15
    label: toy car
    synonyms: [car]
    placement: {x: [0.33, 0.66], y: [-0.28, 0.28], yaw_deg: [-180, 180]}
distractors: true
keep_out: 0.03
max_placement_tries: 200
instructions: ['put the {object} next to the {target}', 'place the {object} beside the {target}']
target: {object: apple, relation: next_to, reference: mug}
success: {max_displacement: 0.005, max_speed: 0.02}
