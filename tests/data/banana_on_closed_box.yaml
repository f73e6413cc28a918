# A test scene (not a shipped task): a 16 x 6 x 21 cm closed cracker box, labelled "box", standing
# on the table. Its word makes it a container; its shape shows a flat top 21 cm up. The target
# region is that top (box frame: origin at the box centre, top at z = 0.105). Units: metres.
name: banana_on_closed_box
description: Put the banana on a closed cracker box standing upright (issue 18, geometry before words); an apple is a distractor.
objects:
  banana:
    role: manipulated
    shape: {kind: ellipsoid, radii: [0.06, 0.018, 0.016]}
    color: [0.95, 0.85, 0.2]
    mass: 0.1
    friction: 0.9
    rolling_friction: 0.003
    label: banana
    placement: {x: [0.35, 0.45], y: [-0.25, -0.12], yaw_deg: [-30, 30]}
  box:
    role: reference
    shape: {kind: box, size: [0.16, 0.06, 0.21]}
    color: [0.8, 0.15, 0.1]
    mass: 0.4
    friction: 0.8
    label: box
    synonyms: [cracker box]
    placement: {x: [0.48, 0.58], y: [0.0, 0.12], yaw_deg: [-20, 20]}
  apple:
    role: distractor
    shape: {kind: apple, radius: 0.04}
    color: [0.75, 0.08, 0.07]
    mass: 0.18
    label: apple
    placement: {x: [0.33, 0.65], y: [-0.28, 0.28]}
keep_out: 0.03
instructions: ["put the {object} on the {target}"]
target:
  object: banana
  relation: "on"
  reference: box
  region: {kind: box, center: [0, 0], half_extents: [0.08, 0.03], z_range: [0.105, 0.135]}
