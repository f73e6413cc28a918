# Apple-to-Mesh-Bowl: the Apple-to-Bowl task with a round bowl that is a mesh file, made by the
# project itself (python -m fgs_sim.household conf/task/meshes). Its collision shape is a V-HACD
# convex decomposition (cached beside the mesh as mesh_bowl.obj.vhacd.obj), so the apple can rest
# inside it; as its convex hull it would rest on a lid that is not there. Distractors: a lemon and
# a mug with a handle (a mesh too). Units: metres, kilograms, degrees. See docs/tasks.md.
name: apple_to_mesh_bowl
description: Put the apple into the mesh bowl; a lemon and a mug with a handle are distractors.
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
  bowl:
    role: reference
    shape:
      kind: mesh
      file: meshes/mesh_bowl.obj       # 17 cm across, 6.5 cm deep, a rounded wall 6 mm thick
      collision: vhacd
      interior: {kind: cylinder, radius: 0.079, z_floor: 0.006, z_rim: 0.065}   # the mesh's own coordinates
    color: [0.8, 0.5, 0.3]
    mass: 0.35
    friction: 0.8
    label: bowl
    synonyms: [dish, basin]
    placement: {x: [0.38, 0.62], y: [-0.25, 0.25], yaw_deg: [-180, 180]}
  lemon:
    role: distractor
    shape: {kind: ellipsoid, radii: [0.035, 0.026, 0.026]}
    color: [0.95, 0.85, 0.15]
    mass: 0.1
    rolling_friction: 0.003
    label: lemon
    synonyms: [citrus]
    placement: {x: [0.33, 0.65], y: [-0.28, 0.28], yaw_deg: [-180, 180]}
  mug:
    role: distractor
    shape: {kind: mesh, file: meshes/mug.obj}   # collision auto: concave, so decomposed
    color: [0.15, 0.35, 0.8]
    mass: 0.3
    label: mug
    synonyms: [cup]
    placement: {x: [0.33, 0.65], y: [-0.28, 0.28], yaw_deg: [-180, 180]}
distractors: true
keep_out: 0.03
max_placement_tries: 200
instructions:
  - "put the {object} in the {target}"
  - "place the {object} into the {target}"
  - "move the {object} into the {target}"
  - "put the {object} into the {target}"
target:
  object: apple
  relation: inside
  reference: bowl
  region: {margin: 0.005}
success:
  fully_inside: true
  max_displacement: 0.005
  max_speed: 0.02
