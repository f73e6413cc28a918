# Sponge-near-Cup: the Sponge-to-Tray scene with the cup as the reference.
# Part of the relations suite (docs/relations.md): one task per relation kind, judged by the
# kind's own success test. Units: metres, kilograms, degrees (keys ending in _deg).
name: sponge_near_cup
description: Put the sponge near the cup (0 to 8 cm apart); a tray and a bar of soap are distractors.
objects:
  sponge:
    role: manipulated
    shape:
      kind: box
      size: [0.1, 0.07, 0.03]
      top_layer_height: 0.008
      top_layer_color: [0.1, 0.55, 0.2]
    color: [0.98, 0.85, 0.2]
    mass: 0.03
    friction: 1.0
    label: sponge
    synonyms: [scrubber]
    placement:
      x: [0.35, 0.62]
      y: [-0.25, 0.25]
      yaw_deg: [-180, 180]
  tray:
    role: distractor
    shape:
      kind: open_box
      size: [0.28, 0.2, 0.025]
      wall: 0.006
      floor: 0.006
    color: [0.25, 0.3, 0.35]
    mass: 0.5
    friction: 0.8
    label: tray
    synonyms: [plate, platter]
    placement:
      x: [0.42, 0.6]
      y: [-0.2, 0.2]
      yaw_deg: [-30, 30]
  soap:
    role: distractor
    shape:
      kind: box
      size: [0.09, 0.055, 0.03]
    color: [0.85, 0.9, 0.95]
    mass: 0.12
    label: soap
    synonyms: [soap bar]
    placement:
      x: [0.33, 0.66]
      y: [-0.28, 0.28]
      yaw_deg: [-180, 180]
  cup:
    role: reference
    shape: {kind: bowl, diameter: 0.08, height: 0.09, wall: 0.005, floor_diameter: 0.07}
    color: [0.8, 0.2, 0.5]
    mass: 0.25
    label: cup
    synonyms: [mug]
    placement:
      x: [0.33, 0.66]
      y: [-0.28, 0.28]
distractors: true
keep_out: 0.03
max_placement_tries: 200
instructions: ['put the {object} near the {target}', 'move the {object} close to the {target}']
target: {object: sponge, relation: near, reference: cup}
success: {max_displacement: 0.005, max_speed: 0.02}
