# Sponge-on-Plate: put a sponge on a dinner plate that is a mesh made by the project itself
# (python -m fgs_sim.household conf/task/meshes): 22 cm across with a rim 2.2 cm high, so its
# top is concave and its collision a V-HACD decomposition. Distractors: a bar of soap and a toy
# car made of primitives in this file (a compound shape). Units: metres, kilograms, degrees.
# See docs/tasks.md.
name: sponge_on_plate
description: Put the sponge on the mesh plate; a bar of soap and a toy car (a compound of boxes and cylinders) are distractors.
objects:
  sponge:
    role: manipulated
    shape: {kind: box, size: [0.1, 0.07, 0.03], top_layer_height: 0.008, top_layer_color: [0.1, 0.55, 0.2]}
    color: [0.98, 0.85, 0.2]
    mass: 0.03
    friction: 1.0
    label: sponge
    synonyms: [scrubber]
    placement: {x: [0.35, 0.62], y: [-0.25, 0.25], yaw_deg: [-180, 180]}
  plate:
    role: reference
    shape:
      kind: mesh
      file: meshes/plate.obj
      interior: {kind: cylinder, radius: 0.09, z_floor: 0.005, z_rim: 0.022}   # the mesh's own coordinates
    color: [0.93, 0.93, 0.9]
    mass: 0.45
    friction: 0.8
    label: plate
    synonyms: [dish, platter]
    placement: {x: [0.42, 0.6], y: [-0.2, 0.2], yaw_deg: [-180, 180]}
  soap:
    role: distractor
    shape: {kind: box, size: [0.09, 0.055, 0.03]}
    color: [0.85, 0.9, 0.95]
    mass: 0.12
    label: soap
    synonyms: [soap bar]
    placement: {x: [0.33, 0.66], y: [-0.28, 0.28], yaw_deg: [-180, 180]}
  car:
    role: distractor
    shape:
      kind: compound
      parts:   # positions in the car's own frame; the object frame is then its bounding box's centre
        - {kind: box, size: [0.11, 0.05, 0.02], pos: [0, 0, 0.022]}                          # body
        - {kind: box, size: [0.05, 0.044, 0.02], pos: [-0.01, 0, 0.042], color: [0.6, 0.8, 0.95]}   # cabin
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
instructions:
  - "put the {object} on the {target}"
  - "place the {object} onto the {target}"
  - "put the {object} onto the {target}"
target:
  object: sponge
  relation: "on"             # quoted: plain on is a YAML boolean
  reference: plate
  region: {margin: 0.005}
success:
  fully_inside: true
  on_height_tolerance: 0.015
  max_displacement: 0.005
  max_speed: 0.02
