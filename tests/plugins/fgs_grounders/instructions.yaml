# The instruction set of the rule grounder (docs/grounding.md reports its accuracy).
# Scenes are data (fgs_grounders.instruction_set: shapes standing on the table, metres, world
# frame: x away from the robot, y to the robot's left). Each instruction gives the expected moved
# object id, the first reference id and the first relation's kind, or `error: true` when the
# grounder must raise GroundingError. Tags group the cases for the report.
scenes:
  apple_to_bowl:        # the paper's Apple-to-Bowl with the simulator's distractors
    objects:
      - {id: apple_0, label: apple, shape: sphere, at: [0.45, 0.15], radius: 0.04, color: [0.75, 0.08, 0.07], synonyms: [red apple, fruit]}
      - {id: bowl_0, label: bowl, shape: bowl, at: [0.52, -0.12], diameter: 0.16, height: 0.06, color: [0.92, 0.92, 0.88], synonyms: [dish, basin]}
      - {id: lemon_0, label: lemon, shape: sphere, at: [0.62, 0.08], radius: 0.03, color: [0.95, 0.85, 0.15], synonyms: [citrus]}
      - {id: cup_0, label: cup, shape: cup, at: [0.36, -0.05], diameter: 0.08, height: 0.09, color: [0.15, 0.35, 0.8], synonyms: [mug]}
  cutter_to_box:        # Cutter-to-Box: a utility knife and an open cardboard box
    objects:
      - {id: cutter_0, label: cutter, shape: knife, at: [0.4, 0.15], size: [0.15, 0.025, 0.015], color: [0.95, 0.55, 0.05], synonyms: [utility knife, box cutter, knife]}
      - {id: box_0, label: box, shape: open_box, at: [0.52, -0.08], size: [0.26, 0.2, 0.07], color: [0.72, 0.55, 0.36], synonyms: [cardboard box, carton]}
      - {id: tape_0, label: tape, shape: cylinder, at: [0.63, 0.16], diameter: 0.09, height: 0.05, color: [0.55, 0.55, 0.58], synonyms: [tape roll]}
      - {id: eraser_0, label: eraser, shape: box, at: [0.35, -0.22], size: [0.06, 0.025, 0.015], color: [0.95, 0.55, 0.65], synonyms: [rubber]}
  sponge_to_tray:       # Sponge-to-Tray: a sponge and a shallow tray (low rim)
    objects:
      - {id: sponge_0, label: sponge, shape: box, at: [0.4, 0.18], size: [0.1, 0.07, 0.03], color: [0.98, 0.85, 0.2], synonyms: [scrubber]}
      - {id: tray_0, label: tray, shape: tray, at: [0.53, -0.08], size: [0.28, 0.2, 0.025], color: [0.25, 0.3, 0.35], synonyms: [plate, platter]}
      - {id: soap_0, label: soap, shape: box, at: [0.63, 0.2], size: [0.09, 0.055, 0.03], color: [0.85, 0.9, 0.95], synonyms: [soap bar]}
      - {id: cup_0, label: cup, shape: cup, at: [0.35, -0.22], diameter: 0.08, height: 0.09, color: [0.8, 0.2, 0.5], synonyms: [mug]}
  flat_tray:            # a tray without walls: "in the tray" must become "on"
    objects:
      - {id: apple_0, label: apple, shape: sphere, at: [0.42, 0.18], radius: 0.04, color: [0.2, 0.7, 0.2]}
      - {id: sponge_0, label: sponge, shape: box, at: [0.62, 0.2], size: [0.1, 0.07, 0.03], color: [0.98, 0.85, 0.2]}
      - {id: tray_0, label: tray, shape: tray, at: [0.52, -0.1], size: [0.3, 0.22, 0.012], support: flat, color: [0.6, 0.45, 0.3]}
  mugs:                 # two mugs told apart by colour or position, a plate, a cube
    objects:
      - {id: mug_0, label: mug, shape: cup, at: [0.45, 0.2], diameter: 0.08, height: 0.1, color: [0.85, 0.1, 0.1]}
      - {id: mug_1, label: mug, shape: cup, at: [0.45, -0.2], diameter: 0.08, height: 0.1, color: [0.1, 0.2, 0.85]}
      - {id: plate_0, label: plate, shape: plate, at: [0.62, 0.0], diameter: 0.22, color: [0.95, 0.95, 0.95]}
      - {id: cube_0, label: cube, shape: box, at: [0.38, 0.0], size: [0.05, 0.05, 0.05], color: [0.15, 0.65, 0.2]}
  boxes:                # a large and a small box, a wooden block, a ball
    objects:
      - {id: box_0, label: box, shape: open_box, at: [0.55, 0.16], size: [0.3, 0.22, 0.08], color: [0.7, 0.55, 0.35]}
      - {id: box_1, label: box, shape: open_box, at: [0.55, -0.18], size: [0.14, 0.12, 0.06], color: [0.7, 0.55, 0.35]}
      - {id: block_0, label: block, shape: box, at: [0.36, 0.0], size: [0.06, 0.03, 0.03], color: [0.6, 0.4, 0.2]}
      - {id: ball_0, label: ball, shape: sphere, at: [0.36, -0.2], radius: 0.03, color: [0.9, 0.5, 0.1]}
  cubes:                # three cubes in a row and a bowl
    objects:
      - {id: cube_0, label: cube, shape: box, at: [0.45, 0.2], size: [0.05, 0.05, 0.05], color: [0.85, 0.1, 0.1]}
      - {id: cube_1, label: cube, shape: box, at: [0.45, 0.0], size: [0.05, 0.05, 0.05], color: [0.15, 0.65, 0.2]}
      - {id: cube_2, label: cube, shape: box, at: [0.45, -0.2], size: [0.05, 0.05, 0.05], color: [0.1, 0.2, 0.85]}
      - {id: bowl_0, label: bowl, shape: bowl, at: [0.65, 0.0], diameter: 0.16, height: 0.06, color: [0.92, 0.92, 0.88]}
  kitchen:              # two fruits (so "the fruit" is ambiguous), a bowl, a plate, a mug
    objects:
      - {id: banana_0, label: banana, shape: box, at: [0.4, 0.2], size: [0.18, 0.04, 0.035], color: [0.95, 0.85, 0.2], support: none}
      - {id: apple_0, label: apple, shape: sphere, at: [0.38, -0.05], radius: 0.04, color: [0.8, 0.1, 0.1]}
      - {id: bowl_0, label: bowl, shape: bowl, at: [0.6, 0.15], diameter: 0.18, height: 0.07, color: [0.3, 0.5, 0.8]}
      - {id: plate_0, label: plate, shape: plate, at: [0.6, -0.15], diameter: 0.22, color: [0.95, 0.95, 0.95]}
      - {id: mug_0, label: mug, shape: cup, at: [0.4, -0.25], diameter: 0.08, height: 0.1, color: [0.1, 0.1, 0.1]}
  desk:                 # office things, matched by open vocabulary
    objects:
      - {id: marker_0, label: marker, shape: box, at: [0.4, 0.15], size: [0.13, 0.02, 0.02], color: [0.1, 0.1, 0.8], support: none}
      - {id: notebook_0, label: notebook, shape: box, at: [0.58, 0.12], size: [0.21, 0.15, 0.015], color: [0.9, 0.3, 0.2]}
      - {id: stapler_0, label: stapler, shape: box, at: [0.38, -0.12], size: [0.15, 0.04, 0.05], color: [0.2, 0.2, 0.2]}
      - {id: basket_0, label: basket, shape: open_box, at: [0.6, -0.15], size: [0.2, 0.16, 0.1], color: [0.7, 0.6, 0.4]}

instructions:
  # ---------------------------------------------------------------- apple_to_bowl
  - {scene: apple_to_bowl, text: "put the apple in the bowl", object: apple_0, reference: bowl_0, relation: inside, tags: [paper]}
  - {scene: apple_to_bowl, text: "place the apple into the bowl", object: apple_0, reference: bowl_0, relation: inside, tags: [paper]}
  - {scene: apple_to_bowl, text: "move the apple into the bowl", object: apple_0, reference: bowl_0, relation: inside, tags: [paper]}
  - {scene: apple_to_bowl, text: "Put the apple into the bowl.", object: apple_0, reference: bowl_0, relation: inside, tags: [paper]}
  - {scene: apple_to_bowl, text: "Could you drop the fruit into the dish?", object: apple_0, reference: bowl_0, relation: inside, tags: [synonym, polite]}
  - {scene: apple_to_bowl, text: "please put the apple inside the bowl", object: apple_0, reference: bowl_0, relation: inside, tags: [polite]}
  - {scene: apple_to_bowl, text: "I'd like you to place the apple in the bowl", object: apple_0, reference: bowl_0, relation: inside, tags: [polite]}
  - {scene: apple_to_bowl, text: "can you pick up the apple and put it in the bowl", object: apple_0, reference: bowl_0, relation: inside, tags: [polite, pick]}
  - {scene: apple_to_bowl, text: "Grab the red apple and drop it into the bowl, please.", object: apple_0, reference: bowl_0, relation: inside, tags: [pick, attribute]}
  - {scene: apple_to_bowl, text: "the apple should go in the bowl", object: apple_0, reference: bowl_0, relation: inside, tags: [copula]}
  - {scene: apple_to_bowl, text: "make sure the apple ends up in the bowl", object: apple_0, reference: bowl_0, relation: inside, tags: [copula]}
  - {scene: apple_to_bowl, text: "apple into the bowl", object: apple_0, reference: bowl_0, relation: inside, tags: [terse]}
  - {scene: apple_to_bowl, text: "put the fruit in the basin", object: apple_0, reference: bowl_0, relation: inside, tags: [synonym]}
  - {scene: apple_to_bowl, text: "move the red fruit to the bowl", object: apple_0, reference: bowl_0, relation: inside, tags: [attribute, default]}
  - {scene: apple_to_bowl, text: "put the apple in the middle of the bowl", object: apple_0, reference: bowl_0, relation: inside, tags: [region]}
  - {scene: apple_to_bowl, text: "put the apple in the bowl, near the left edge", object: apple_0, reference: bowl_0, relation: inside, tags: [region]}
  - {scene: apple_to_bowl, text: "place the apple in the bowl near its front edge", object: apple_0, reference: bowl_0, relation: inside, tags: [region]}
  - {scene: apple_to_bowl, text: "put the apple on the bowl", object: apple_0, reference: bowl_0, relation: inside, tags: [reinterpret]}
  - {scene: apple_to_bowl, text: "would you kindly set the apple down in the bowl", object: apple_0, reference: bowl_0, relation: inside, tags: [polite]}
  - {scene: apple_to_bowl, text: "take the apple and put it into the bowl", object: apple_0, reference: bowl_0, relation: inside, tags: [pick]}
  - {scene: apple_to_bowl, text: "pick the apple up and place it in the bowl", object: apple_0, reference: bowl_0, relation: inside, tags: [pick]}
  - {scene: apple_to_bowl, text: "put the lemon in the bowl", object: lemon_0, reference: bowl_0, relation: inside, tags: [distractor]}
  - {scene: apple_to_bowl, text: "drop the yellow fruit into the cup", object: lemon_0, reference: cup_0, relation: inside, tags: [attribute]}
  - {scene: apple_to_bowl, text: "put the citrus next to the bowl", object: lemon_0, reference: bowl_0, relation: next_to, tags: [synonym]}
  - {scene: apple_to_bowl, text: "put the apple next to the cup", object: apple_0, reference: cup_0, relation: next_to}
  - {scene: apple_to_bowl, text: "place the apple beside the mug", object: apple_0, reference: cup_0, relation: next_to, tags: [synonym]}
  - {scene: apple_to_bowl, text: "put the apple to the left of the bowl", object: apple_0, reference: bowl_0, relation: left_of}
  - {scene: apple_to_bowl, text: "put the apple behind the bowl", object: apple_0, reference: bowl_0, relation: behind}
  - {scene: apple_to_bowl, text: "put the apple in front of the cup", object: apple_0, reference: cup_0, relation: in_front_of}
  - {scene: apple_to_bowl, text: "move the apple near the lemon", object: apple_0, reference: lemon_0, relation: near}
  - {scene: apple_to_bowl, text: "move the apple away from the cup", object: apple_0, reference: cup_0, relation: away_from}
  - {scene: apple_to_bowl, text: "put the blue cup to the right of the bowl", object: cup_0, reference: bowl_0, relation: right_of, tags: [attribute]}
  - {scene: sponge_to_tray, text: "place the sponge right of the tray", object: sponge_0, reference: tray_0, relation: right_of, tags: [directional]}
  - {scene: sponge_to_tray, text: "put the sponge right next to the tray", object: sponge_0, reference: tray_0, relation: next_to, tags: [directional]}
  - {scene: apple_to_bowl, text: "place the apple left of the bowl", object: apple_0, reference: bowl_0, relation: left_of, tags: [directional]}
  - {scene: apple_to_bowl, text: "put the apple into the dish, please", object: apple_0, reference: bowl_0, relation: inside, tags: [synonym]}
  - {scene: apple_to_bowl, text: "Kindly place the apple in the center of the bowl.", object: apple_0, reference: bowl_0, relation: inside, tags: [region]}
  - {scene: apple_to_bowl, text: "toss the apple into the bowl", object: apple_0, reference: bowl_0, relation: inside}
  - {scene: apple_to_bowl, text: "put the banana in the bowl", error: true, tags: [negative, missing]}
  - {scene: apple_to_bowl, text: "put the apple in the box", error: true, tags: [negative, missing]}
  - {scene: apple_to_bowl, text: "put the phone in the bowl", error: true, tags: [negative, missing]}
  - {scene: apple_to_bowl, text: "put the apple and the lemon in the bowl", error: true, tags: [negative, two_objects]}
  - {scene: apple_to_bowl, text: "pick up the apple", error: true, tags: [negative, no_goal]}
  - {scene: apple_to_bowl, text: "", error: true, tags: [negative, empty]}
  - {scene: apple_to_bowl, text: "Mets la pomme dans le bol", error: true, tags: [negative, language]}
  - {scene: apple_to_bowl, text: "リンゴをボウルに入れて", error: true, tags: [negative, language]}
  - {scene: apple_to_bowl, text: "put the green apple in the bowl", error: true, tags: [negative, attribute]}
  - {scene: apple_to_bowl, text: "put the apple in the apple", error: true, tags: [negative, self]}
  - {scene: apple_to_bowl, text: "put it in the bowl", error: true, tags: [negative, pronoun]}
  - {scene: sponge_to_tray, text: "put the sponge in the fridge", error: true, tags: [negative, absent]}
  - {scene: sponge_to_tray, text: "put the sponge in the oven", error: true, tags: [negative, absent]}
  - {scene: sponge_to_tray, text: "put the sponge in the window", error: true, tags: [negative, absent]}
  - {scene: apple_to_bowl, text: "put the apple in the microwave", error: true, tags: [negative, absent]}
  - {scene: apple_to_bowl, text: "put the apple in the oven", error: true, tags: [negative, absent]}
  - {scene: apple_to_bowl, text: "put the apple in the printer", error: true, tags: [negative, absent]}
  - {scene: cutter_to_box, text: "put the cutter in the printer", error: true, tags: [negative, absent]}
  - {scene: cutter_to_box, text: "put the cutter in the dishwasher", error: true, tags: [negative, absent]}
  - {scene: cutter_to_box, text: "put the cutter in the window", error: true, tags: [negative, absent]}
  - {scene: flat_tray, text: "put the apple in the fridge", error: true, tags: [negative, absent]}
  - {scene: flat_tray, text: "put the apple in the printer", error: true, tags: [negative, absent]}
  - {scene: flat_tray, text: "put the apple in the microwave", error: true, tags: [negative, absent]}
  - {scene: apple_to_bowl, text: "put all the fruit in the bowl", error: true, tags: [negative, quantifier]}

  # ---------------------------------------------------------------- cutter_to_box
  - {scene: cutter_to_box, text: "put the cutter in the box", object: cutter_0, reference: box_0, relation: inside, tags: [paper]}
  - {scene: cutter_to_box, text: "place the cutter into the box", object: cutter_0, reference: box_0, relation: inside, tags: [paper]}
  - {scene: cutter_to_box, text: "move the cutter into the box", object: cutter_0, reference: box_0, relation: inside, tags: [paper]}
  - {scene: cutter_to_box, text: "put the knife in the box", object: cutter_0, reference: box_0, relation: inside, tags: [synonym]}
  - {scene: cutter_to_box, text: "put the utility knife into the cardboard box", object: cutter_0, reference: box_0, relation: inside, tags: [synonym]}
  - {scene: cutter_to_box, text: "put the box cutter in the carton", object: cutter_0, reference: box_0, relation: inside, tags: [synonym]}
  - {scene: cutter_to_box, text: "could you store the blade inside the box?", object: cutter_0, reference: box_0, relation: inside, tags: [synonym, polite]}
  - {scene: cutter_to_box, text: "please pick up the orange cutter and place it in the open box", object: cutter_0, reference: box_0, relation: inside, tags: [attribute, pick]}
  - {scene: cutter_to_box, text: "I want the knife in the box", object: cutter_0, reference: box_0, relation: inside, tags: [copula]}
  - {scene: cutter_to_box, text: "stash the cutter in the box, near the back side", object: cutter_0, reference: box_0, relation: inside, tags: [region]}
  - {scene: cutter_to_box, text: "put the cutter in the box and align it with the box", object: cutter_0, reference: box_0, relation: inside, tags: [combination]}
  - {scene: cutter_to_box, text: "place the cutter in the box, aligned with the box", object: cutter_0, reference: box_0, relation: inside, tags: [combination]}
  - {scene: cutter_to_box, text: "put the cutter in the left half of the box", object: cutter_0, reference: box_0, relation: inside, tags: [region]}
  - {scene: cutter_to_box, text: "put the cutter on the box", object: cutter_0, reference: box_0, relation: inside, tags: [reinterpret]}
  - {scene: cutter_to_box, text: "place the knife aligned with the box", object: cutter_0, reference: box_0, relation: aligned_with}
  - {scene: cutter_to_box, text: "put the cutter parallel to the tape", object: cutter_0, reference: tape_0, relation: aligned_with}
  - {scene: cutter_to_box, text: "put the eraser into the box", object: eraser_0, reference: box_0, relation: inside, tags: [distractor]}
  - {scene: cutter_to_box, text: "put the rubber in the box", object: eraser_0, reference: box_0, relation: inside, tags: [synonym]}
  - {scene: cutter_to_box, text: "put the tape roll next to the box", object: tape_0, reference: box_0, relation: next_to, tags: [distractor]}
  - {scene: cutter_to_box, text: "move the cutter to the right of the tape", object: cutter_0, reference: tape_0, relation: right_of}
  - {scene: cutter_to_box, text: "move the knife in front of the box", object: cutter_0, reference: box_0, relation: in_front_of}
  - {scene: cutter_to_box, text: "set the cutter down behind the eraser", object: cutter_0, reference: eraser_0, relation: behind}
  - {scene: cutter_to_box, text: "get the cutter into the box", object: cutter_0, reference: box_0, relation: inside}
  - {scene: cutter_to_box, text: "Hey robot, would you put the cutter into the box?", object: cutter_0, reference: box_0, relation: inside, tags: [polite]}
  - {scene: cutter_to_box, text: "put the tool in the box", object: cutter_0, reference: box_0, relation: inside, tags: [synonym]}
  - {scene: cutter_to_box, text: "drop the cutter into the container", object: cutter_0, reference: box_0, relation: inside, tags: [synonym]}
  - {scene: cutter_to_box, text: "put the scissors in the box", object: cutter_0, reference: box_0, relation: inside, tags: [synonym]}
  - {scene: cutter_to_box, text: "put the hammer in the box", error: true, tags: [negative, missing]}
  - {scene: cutter_to_box, text: "put the cutter in the drawer", error: true, tags: [negative, missing]}
  - {scene: cutter_to_box, text: "put the cutter and the eraser in the box", error: true, tags: [negative, two_objects]}
  - {scene: cutter_to_box, text: "put the cutter in the box and the tape next to it", error: true, tags: [negative, two_objects]}
  - {scene: cutter_to_box, text: "lege das Messer in die Kiste", error: true, tags: [negative, language]}
  - {scene: cutter_to_box, text: "put the cutter", error: true, tags: [negative, no_goal]}
  - {scene: cutter_to_box, text: "put the blue cutter in the box", error: true, tags: [negative, attribute]}

  # ---------------------------------------------------------------- sponge_to_tray
  - {scene: sponge_to_tray, text: "put the sponge on the tray", object: sponge_0, reference: tray_0, relation: "on", tags: [paper]}
  - {scene: sponge_to_tray, text: "place the sponge onto the tray", object: sponge_0, reference: tray_0, relation: "on", tags: [paper]}
  - {scene: sponge_to_tray, text: "move the sponge onto the tray", object: sponge_0, reference: tray_0, relation: "on", tags: [paper]}
  - {scene: sponge_to_tray, text: "put the sponge onto the tray", object: sponge_0, reference: tray_0, relation: "on", tags: [paper]}
  - {scene: sponge_to_tray, text: "I'd like you to put the sponge on top of the tray, please", object: sponge_0, reference: tray_0, relation: "on", tags: [polite]}
  - {scene: sponge_to_tray, text: "could you lay the scrubber on the tray", object: sponge_0, reference: tray_0, relation: "on", tags: [synonym, polite]}
  - {scene: sponge_to_tray, text: "put the yellow sponge in the tray", object: sponge_0, reference: tray_0, relation: inside, tags: [attribute]}
  - {scene: sponge_to_tray, text: "place the sponge in the middle of the tray", object: sponge_0, reference: tray_0, relation: inside, tags: [region]}
  - {scene: sponge_to_tray, text: "put the sponge on the tray near the right edge", object: sponge_0, reference: tray_0, relation: "on", tags: [region]}
  - {scene: sponge_to_tray, text: "put the sponge on the tray, in the back left corner", object: sponge_0, reference: tray_0, relation: "on", tags: [region]}
  - {scene: sponge_to_tray, text: "move the sponge to the tray", object: sponge_0, reference: tray_0, relation: inside, tags: [default]}
  - {scene: sponge_to_tray, text: "pick up the sponge and set it on the tray", object: sponge_0, reference: tray_0, relation: "on", tags: [pick]}
  - {scene: sponge_to_tray, text: "the sponge belongs on the tray", object: sponge_0, reference: tray_0, relation: "on", tags: [copula]}
  - {scene: sponge_to_tray, text: "put the sponge on the platter", object: sponge_0, reference: tray_0, relation: "on", tags: [synonym]}
  - {scene: sponge_to_tray, text: "place the sponge on the tray, aligned with the tray", object: sponge_0, reference: tray_0, relation: "on", tags: [combination]}
  - {scene: sponge_to_tray, text: "put the soap on the tray", object: soap_0, reference: tray_0, relation: "on", tags: [distractor]}
  - {scene: sponge_to_tray, text: "put the bar of soap next to the tray", object: soap_0, reference: tray_0, relation: next_to, tags: [distractor]}
  - {scene: sponge_to_tray, text: "put the sponge next to the soap", object: sponge_0, reference: soap_0, relation: next_to}
  - {scene: sponge_to_tray, text: "place the sponge in front of the tray", object: sponge_0, reference: tray_0, relation: in_front_of}
  - {scene: sponge_to_tray, text: "put the sponge to the right of the cup", object: sponge_0, reference: cup_0, relation: right_of}
  - {scene: sponge_to_tray, text: "put the sponge in the pink cup", object: sponge_0, reference: cup_0, relation: inside, tags: [attribute]}
  - {scene: sponge_to_tray, text: "put the sponge upright on the tray", object: sponge_0, reference: tray_0, relation: upright, tags: [upright]}
  - {scene: sponge_to_tray, text: "put the sponge on the tray upright", object: sponge_0, reference: tray_0, relation: "on", tags: [upright]}
  - {scene: sponge_to_tray, text: "now put the sponge on the tray carefully", object: sponge_0, reference: tray_0, relation: "on", tags: [polite]}
  - {scene: sponge_to_tray, text: "go ahead and slide the sponge onto the tray", object: sponge_0, reference: tray_0, relation: "on", tags: [polite]}
  - {scene: sponge_to_tray, text: "put the towel on the tray", error: true, tags: [negative, missing]}
  - {scene: sponge_to_tray, text: "put the sponge in the bowl", error: true, tags: [negative, missing]}
  - {scene: sponge_to_tray, text: "put the sponge and the soap on the tray", error: true, tags: [negative, two_objects]}
  - {scene: sponge_to_tray, text: "put the sponge on the tray and the soap in the cup", error: true, tags: [negative, two_objects]}
  - {scene: sponge_to_tray, text: "put the sponge on the sponge", error: true, tags: [negative, self]}
  - {scene: sponge_to_tray, text: "pon la esponja en la bandeja", error: true, tags: [negative, language]}
  - {scene: sponge_to_tray, text: "put the sponge on top of it", error: true, tags: [negative, pronoun]}

  # ---------------------------------------------------------------- flat_tray
  - {scene: flat_tray, text: "put the apple in the tray", object: apple_0, reference: tray_0, relation: "on", tags: [reinterpret]}
  - {scene: flat_tray, text: "put the apple on the tray", object: apple_0, reference: tray_0, relation: "on"}
  - {scene: flat_tray, text: "drop the sponge into the tray", object: sponge_0, reference: tray_0, relation: "on", tags: [reinterpret]}
  - {scene: flat_tray, text: "move the green apple to the tray", object: apple_0, reference: tray_0, relation: "on", tags: [attribute, default]}
  - {scene: flat_tray, text: "put the fruit in the middle of the tray", object: apple_0, reference: tray_0, relation: "on", tags: [region]}
  - {scene: flat_tray, text: "put the sponge beside the apple", object: sponge_0, reference: apple_0, relation: next_to}
  - {scene: flat_tray, text: "put the red apple on the tray", error: true, tags: [negative, attribute]}

  # ---------------------------------------------------------------- mugs
  - {scene: mugs, text: "put the red mug on the plate", object: mug_0, reference: plate_0, relation: "on", tags: [attribute]}
  - {scene: mugs, text: "put the blue mug on the plate", object: mug_1, reference: plate_0, relation: "on", tags: [attribute]}
  - {scene: mugs, text: "place the mug on the left onto the plate", object: mug_0, reference: plate_0, relation: "on", tags: [position]}
  - {scene: mugs, text: "place the mug on the right on top of the plate", object: mug_1, reference: plate_0, relation: "on", tags: [position]}
  - {scene: mugs, text: "put the left mug next to the cube", object: mug_0, reference: cube_0, relation: next_to, tags: [position]}
  - {scene: mugs, text: "put the rightmost mug behind the cube", object: mug_1, reference: cube_0, relation: behind, tags: [position]}
  - {scene: mugs, text: "move the red cup next to the blue cup", object: mug_0, reference: mug_1, relation: next_to, tags: [attribute, synonym]}
  - {scene: mugs, text: "put the blue mug next to the other mug", object: mug_1, reference: mug_0, relation: next_to, tags: [attribute]}
  - {scene: mugs, text: "put the cube in the red mug", object: cube_0, reference: mug_0, relation: inside, tags: [attribute]}
  - {scene: mugs, text: "put the green cube into the blue mug", object: cube_0, reference: mug_1, relation: inside, tags: [attribute]}
  - {scene: mugs, text: "put the cube on the plate", object: cube_0, reference: plate_0, relation: "on"}
  - {scene: mugs, text: "put the block on the dish", object: cube_0, reference: plate_0, relation: "on", tags: [synonym]}
  - {scene: mugs, text: "put the cube in the plate", object: cube_0, reference: plate_0, relation: "on", tags: [reinterpret]}
  - {scene: mugs, text: "place the red mug upright on the plate", object: mug_0, reference: plate_0, relation: upright, tags: [upright]}
  - {scene: mugs, text: "set the mug that is blue to the left of the plate", object: mug_1, reference: plate_0, relation: left_of, tags: [attribute]}
  - {scene: mugs, text: "put the one on the left on the plate", object: mug_0, reference: plate_0, relation: "on", tags: [position]}
  - {scene: mugs, text: "put the red one in front of the plate", object: mug_0, reference: plate_0, relation: in_front_of, tags: [attribute]}
  - {scene: mugs, text: "put the red mug to the right of the plate from the robot's point of view", object: mug_0, reference: plate_0, relation: right_of, tags: [frame]}
  - {scene: mugs, text: "put a mug on the plate", object: mug_0, reference: plate_0, relation: "on", tags: [indefinite]}
  - {scene: mugs, text: "put the mug on the plate", error: true, tags: [negative, ambiguous]}
  - {scene: mugs, text: "put the cube in the mug", error: true, tags: [negative, ambiguous]}
  - {scene: mugs, text: "put the green mug on the plate", error: true, tags: [negative, attribute]}
  - {scene: mugs, text: "put the red mug and the blue mug on the plate", error: true, tags: [negative, two_objects]}
  - {scene: mugs, text: "put both mugs on the plate", error: true, tags: [negative, quantifier]}
  - {scene: mugs, text: "put the bottle on the plate", error: true, tags: [negative, missing]}

  # ---------------------------------------------------------------- boxes
  - {scene: boxes, text: "put the block in the larger box", object: block_0, reference: box_0, relation: inside, tags: [size]}
  - {scene: boxes, text: "put the block in the smaller box", object: block_0, reference: box_1, relation: inside, tags: [size]}
  - {scene: boxes, text: "put the ball into the big box", object: ball_0, reference: box_0, relation: inside, tags: [size]}
  - {scene: boxes, text: "drop the ball into the smallest box", object: ball_0, reference: box_1, relation: inside, tags: [size]}
  - {scene: boxes, text: "put the wooden block inside the box on the left", object: block_0, reference: box_0, relation: inside, tags: [position]}
  - {scene: boxes, text: "put the block in the box on the right", object: block_0, reference: box_1, relation: inside, tags: [position]}
  - {scene: boxes, text: "place the orange ball in the large box, near the front edge", object: ball_0, reference: box_0, relation: inside, tags: [size, region]}
  - {scene: boxes, text: "move the block next to the ball", object: block_0, reference: ball_0, relation: next_to}
  - {scene: boxes, text: "move the small box next to the big box", object: box_1, reference: box_0, relation: next_to, tags: [size]}
  - {scene: boxes, text: "put the block in the larger carton", object: block_0, reference: box_0, relation: inside, tags: [synonym, size]}
  - {scene: boxes, text: "put the toy block in the little box", object: block_0, reference: box_1, relation: inside, tags: [size]}
  - {scene: boxes, text: "put the ball away from the block", object: ball_0, reference: block_0, relation: away_from}
  - {scene: boxes, text: "put the ball in the box", error: true, tags: [negative, ambiguous]}
  - {scene: boxes, text: "put the block in the bowl", error: true, tags: [negative, missing]}
  - {scene: boxes, text: "put the block and the ball in the big box", error: true, tags: [negative, two_objects]}

  # ---------------------------------------------------------------- cubes
  - {scene: cubes, text: "put the red cube in the bowl", object: cube_0, reference: bowl_0, relation: inside, tags: [attribute]}
  - {scene: cubes, text: "put the green cube in the bowl", object: cube_1, reference: bowl_0, relation: inside, tags: [attribute]}
  - {scene: cubes, text: "put the blue block into the bowl", object: cube_2, reference: bowl_0, relation: inside, tags: [attribute, synonym]}
  - {scene: cubes, text: "put the leftmost cube in the bowl", object: cube_0, reference: bowl_0, relation: inside, tags: [position]}
  - {scene: cubes, text: "put the rightmost cube in the bowl", object: cube_2, reference: bowl_0, relation: inside, tags: [position]}
  - {scene: cubes, text: "put the middle cube in the bowl", object: cube_1, reference: bowl_0, relation: inside, tags: [position]}
  - {scene: cubes, text: "put the cube in the middle into the bowl", object: cube_1, reference: bowl_0, relation: inside, tags: [position]}
  - {scene: cubes, text: "put the one on the right in the bowl", object: cube_2, reference: bowl_0, relation: inside, tags: [position]}
  - {scene: cubes, text: "put the red cube next to the blue cube", object: cube_0, reference: cube_2, relation: next_to, tags: [attribute]}
  - {scene: cubes, text: "put the blue cube on top of the green cube", object: cube_2, reference: cube_1, relation: "on", tags: [attribute]}
  - {scene: cubes, text: "stack the red cube on the green one", object: cube_0, reference: cube_1, relation: "on", tags: [attribute]}
  - {scene: cubes, text: "put the green cube to the left of the red cube", object: cube_1, reference: cube_0, relation: left_of, tags: [attribute]}
  - {scene: cubes, text: "put the red cube behind the bowl", object: cube_0, reference: bowl_0, relation: behind, tags: [attribute]}
  - {scene: cubes, text: "put the red cube in the bowl, near the right edge", object: cube_0, reference: bowl_0, relation: inside, tags: [attribute, region]}
  - {scene: cubes, text: "put the cube in the bowl", error: true, tags: [negative, ambiguous]}
  - {scene: cubes, text: "put the yellow cube in the bowl", error: true, tags: [negative, attribute]}
  - {scene: cubes, text: "put every cube in the bowl", error: true, tags: [negative, quantifier]}

  # ---------------------------------------------------------------- kitchen
  - {scene: kitchen, text: "put the banana in the bowl", object: banana_0, reference: bowl_0, relation: inside}
  - {scene: kitchen, text: "put the apple on the plate", object: apple_0, reference: plate_0, relation: "on"}
  - {scene: kitchen, text: "put the yellow fruit in the bowl", object: banana_0, reference: bowl_0, relation: inside, tags: [attribute]}
  - {scene: kitchen, text: "put the red fruit on the plate", object: apple_0, reference: plate_0, relation: "on", tags: [attribute]}
  - {scene: kitchen, text: "put the apple in the blue bowl", object: apple_0, reference: bowl_0, relation: inside, tags: [attribute]}
  - {scene: kitchen, text: "put the banana next to the mug", object: banana_0, reference: mug_0, relation: next_to}
  - {scene: kitchen, text: "put the apple in the black cup", object: apple_0, reference: mug_0, relation: inside, tags: [attribute, synonym]}
  - {scene: kitchen, text: "put the mug to the left of the plate", object: mug_0, reference: plate_0, relation: left_of}
  - {scene: kitchen, text: "place the apple onto the plate, near its left edge", object: apple_0, reference: plate_0, relation: "on", tags: [region]}
  - {scene: kitchen, text: "move the coffee mug onto the plate", object: mug_0, reference: plate_0, relation: "on"}
  - {scene: kitchen, text: "put the apple on the table next to the plate", object: apple_0, reference: plate_0, relation: next_to, tags: [table]}
  - {scene: kitchen, text: "put the fruit in the bowl", error: true, tags: [negative, ambiguous]}
  - {scene: kitchen, text: "put the dish next to the mug", error: true, tags: [negative, ambiguous]}
  - {scene: kitchen, text: "put the orange in the bowl", error: true, tags: [negative, missing]}
  - {scene: kitchen, text: "put the apple and the banana on the plate", error: true, tags: [negative, two_objects]}
  - {scene: kitchen, text: "put the apple on the table", error: true, tags: [negative, no_goal]}

  # ---------------------------------------------------------------- desk
  - {scene: desk, text: "put the marker in the basket", object: marker_0, reference: basket_0, relation: inside}
  - {scene: desk, text: "put the pen in the basket", error: true, tags: [negative, missing]}
  - {scene: desk, text: "put the stapler on the notebook", object: stapler_0, reference: notebook_0, relation: "on"}
  - {scene: desk, text: "put the marker on top of the notebook", object: marker_0, reference: notebook_0, relation: "on"}
  - {scene: desk, text: "place the stapler next to the notebook", object: stapler_0, reference: notebook_0, relation: next_to}
  - {scene: desk, text: "put the marker aligned with the notebook", object: marker_0, reference: notebook_0, relation: aligned_with}
  - {scene: desk, text: "put the stapler into the bin", error: true, tags: [negative, missing]}
  - {scene: desk, text: "move the marker behind the stapler", object: marker_0, reference: stapler_0, relation: behind}
  - {scene: desk, text: "put the blue marker in the basket", object: marker_0, reference: basket_0, relation: inside, tags: [attribute]}
  - {scene: desk, text: "put the notebook in the basket", object: notebook_0, reference: basket_0, relation: inside}
  - {scene: desk, text: "put the laptop in the basket", error: true, tags: [negative, missing]}
  - {scene: desk, text: "put the marker in the basket and the stapler on the notebook", error: true, tags: [negative, two_objects]}

  # ---------------------------------------------------------------- held-out
  # Written after the grammar above was settled and run once before any change: the first-run
  # result is reported in docs/grounding.md.
  - {scene: apple_to_bowl, text: "Robot, please place the apple in the bowl.", object: apple_0, reference: bowl_0, relation: inside, tags: [heldout]}
  - {scene: apple_to_bowl, text: "Would you mind putting the apple into the bowl?", object: apple_0, reference: bowl_0, relation: inside, tags: [heldout]}
  - {scene: apple_to_bowl, text: "Let's put the apple in the bowl", object: apple_0, reference: bowl_0, relation: inside, tags: [heldout]}
  - {scene: apple_to_bowl, text: "Your task is to move the apple into the bowl", object: apple_0, reference: bowl_0, relation: inside, tags: [heldout]}
  - {scene: apple_to_bowl, text: "Lift the apple and lower it into the bowl", object: apple_0, reference: bowl_0, relation: inside, tags: [heldout]}
  - {scene: apple_to_bowl, text: "Put the apple down inside the bowl", object: apple_0, reference: bowl_0, relation: inside, tags: [heldout]}
  - {scene: apple_to_bowl, text: "Place the lemon beside the bowl, please", object: lemon_0, reference: bowl_0, relation: next_to, tags: [heldout]}
  - {scene: apple_to_bowl, text: "Put the apple close to the blue cup", object: apple_0, reference: cup_0, relation: near, tags: [heldout]}
  - {scene: apple_to_bowl, text: "Set the cup on the right side of the bowl", object: cup_0, reference: bowl_0, relation: right_of, tags: [heldout]}
  - {scene: apple_to_bowl, text: "Put the pear in the bowl", error: true, tags: [heldout, negative, missing]}
  - {scene: apple_to_bowl, text: "Put the apple and the cup into the bowl", error: true, tags: [heldout, negative, two_objects]}
  - {scene: apple_to_bowl, text: "bowl", error: true, tags: [heldout, negative, no_goal]}
  - {scene: cutter_to_box, text: "Please pick up the utility knife and put it into the box.", object: cutter_0, reference: box_0, relation: inside, tags: [heldout]}
  - {scene: cutter_to_box, text: "Could you please place the cutter inside the cardboard box?", object: cutter_0, reference: box_0, relation: inside, tags: [heldout]}
  - {scene: cutter_to_box, text: "Move the box cutter into the open box", object: cutter_0, reference: box_0, relation: inside, tags: [heldout]}
  - {scene: cutter_to_box, text: "Pack the knife into the carton", object: cutter_0, reference: box_0, relation: inside, tags: [heldout]}
  - {scene: cutter_to_box, text: "Put the cutter in the box near the front", object: cutter_0, reference: box_0, relation: inside, tags: [heldout]}
  - {scene: cutter_to_box, text: "Place the eraser behind the tape", object: eraser_0, reference: tape_0, relation: behind, tags: [heldout]}
  - {scene: cutter_to_box, text: "Put the pink eraser in the box", object: eraser_0, reference: box_0, relation: inside, tags: [heldout]}
  - {scene: cutter_to_box, text: "Put the tape on top of the box", object: tape_0, reference: box_0, relation: inside, tags: [heldout]}
  - {scene: cutter_to_box, text: "Put the screwdriver in the box", error: true, tags: [heldout, negative, missing]}
  - {scene: cutter_to_box, text: "Put the cutter into the box, then put the eraser next to it", error: true, tags: [heldout, negative, two_objects]}
  - {scene: sponge_to_tray, text: "Please put the sponge onto the tray.", object: sponge_0, reference: tray_0, relation: "on", tags: [heldout]}
  - {scene: sponge_to_tray, text: "Can you move the yellow sponge on to the tray?", object: sponge_0, reference: tray_0, relation: "on", tags: [heldout]}
  - {scene: sponge_to_tray, text: "Lay the sponge flat on the tray", object: sponge_0, reference: tray_0, relation: "on", tags: [heldout]}
  - {scene: sponge_to_tray, text: "Drop the sponge on the tray near the left side", object: sponge_0, reference: tray_0, relation: "on", tags: [heldout]}
  - {scene: sponge_to_tray, text: "Put the soap bar next to the cup", object: soap_0, reference: cup_0, relation: next_to, tags: [heldout]}
  - {scene: sponge_to_tray, text: "Place the cup behind the tray", object: cup_0, reference: tray_0, relation: behind, tags: [heldout]}
  - {scene: sponge_to_tray, text: "Put the sponge on the plate", object: sponge_0, reference: tray_0, relation: "on", tags: [heldout]}
  - {scene: sponge_to_tray, text: "Put the brush on the tray", error: true, tags: [heldout, negative, missing]}
  - {scene: sponge_to_tray, text: "Put everything on the tray", error: true, tags: [heldout, negative, quantifier]}
  - {scene: mugs, text: "Put the blue one on the plate", object: mug_1, reference: plate_0, relation: "on", tags: [heldout]}
  - {scene: mugs, text: "Move the mug on the left next to the plate", object: mug_0, reference: plate_0, relation: next_to, tags: [heldout]}
  - {scene: mugs, text: "Place the green cube in front of the red mug", object: cube_0, reference: mug_0, relation: in_front_of, tags: [heldout]}
  - {scene: mugs, text: "Put the cube between the mugs", error: true, tags: [heldout, negative, ambiguous]}
  - {scene: boxes, text: "Put the ball in the bigger box", object: ball_0, reference: box_0, relation: inside, tags: [heldout]}
  - {scene: boxes, text: "Place the block inside the little box", object: block_0, reference: box_1, relation: inside, tags: [heldout]}
  - {scene: boxes, text: "Put the block on the ball", object: block_0, reference: ball_0, relation: "on", tags: [heldout]}
  - {scene: cubes, text: "Put the cube on the left into the bowl", object: cube_0, reference: bowl_0, relation: inside, tags: [heldout]}
  - {scene: cubes, text: "Drop the red block in the bowl", object: cube_0, reference: bowl_0, relation: inside, tags: [heldout]}
  - {scene: cubes, text: "Put the blue cube to the right of the green cube", object: cube_2, reference: cube_1, relation: right_of, tags: [heldout]}
  - {scene: cubes, text: "Put the purple cube in the bowl", error: true, tags: [heldout, negative, attribute]}
  - {scene: kitchen, text: "Put the banana on the plate", object: banana_0, reference: plate_0, relation: "on", tags: [heldout]}
  - {scene: kitchen, text: "Put the apple into the mug", object: apple_0, reference: mug_0, relation: inside, tags: [heldout]}
  - {scene: kitchen, text: "Place the mug beside the bowl", object: mug_0, reference: bowl_0, relation: next_to, tags: [heldout]}
  - {scene: kitchen, text: "Put the grapes in the bowl", error: true, tags: [heldout, negative, missing]}
  - {scene: desk, text: "Put the marker into the basket, please", object: marker_0, reference: basket_0, relation: inside, tags: [heldout]}
  - {scene: desk, text: "Place the stapler on top of the notebook", object: stapler_0, reference: notebook_0, relation: "on", tags: [heldout]}
  - {scene: desk, text: "Put the notebook next to the basket", object: notebook_0, reference: basket_0, relation: next_to, tags: [heldout]}
  - {scene: desk, text: "Put the scissors in the basket", error: true, tags: [heldout, negative, missing]}

  # ---------------------------------------------------------------- held-out, second batch
  # Written after docs/grounding.md reported the first batch, run once before any change.
  - {scene: apple_to_bowl, text: "Carefully drop the apple in the bowl.", object: apple_0, reference: bowl_0, relation: inside, tags: [heldout2]}
  - {scene: apple_to_bowl, text: "Put the red apple into the white bowl", object: apple_0, reference: bowl_0, relation: inside, tags: [heldout2]}
  - {scene: apple_to_bowl, text: "Place the apple so that it is in the bowl", object: apple_0, reference: bowl_0, relation: inside, tags: [heldout2]}
  - {scene: apple_to_bowl, text: "Move the apple over to the bowl", object: apple_0, reference: bowl_0, relation: inside, tags: [heldout2]}
  - {scene: apple_to_bowl, text: "Put the apple in the cup", object: apple_0, reference: cup_0, relation: inside, tags: [heldout2]}
  - {scene: apple_to_bowl, text: "Place the lemon to the left of the apple", object: lemon_0, reference: apple_0, relation: left_of, tags: [heldout2]}
  - {scene: apple_to_bowl, text: "Put the bowl next to the apple", object: bowl_0, reference: apple_0, relation: next_to, tags: [heldout2]}
  - {scene: apple_to_bowl, text: "Put the apple in the bowl please thanks", object: apple_0, reference: bowl_0, relation: inside, tags: [heldout2]}
  - {scene: apple_to_bowl, text: "Put the cup upside down", error: true, tags: [heldout2, negative, no_goal]}
  - {scene: apple_to_bowl, text: "Throw the apple away", error: true, tags: [heldout2, negative, no_goal]}
  - {scene: cutter_to_box, text: "Place the utility knife inside the box, near the right side", object: cutter_0, reference: box_0, relation: inside, tags: [heldout2]}
  - {scene: cutter_to_box, text: "Put the cutter in the box, parallel to its long side", object: cutter_0, reference: box_0, relation: inside, tags: [heldout2]}
  - {scene: cutter_to_box, text: "Put the tape in the box", object: tape_0, reference: box_0, relation: inside, tags: [heldout2]}
  - {scene: cutter_to_box, text: "Move the eraser next to the cutter", object: eraser_0, reference: cutter_0, relation: next_to, tags: [heldout2]}
  - {scene: cutter_to_box, text: "Can you put the orange knife in the brown box?", object: cutter_0, reference: box_0, relation: inside, tags: [heldout2]}
  - {scene: cutter_to_box, text: "Put the cutter in the basket", error: true, tags: [heldout2, negative, missing]}
  - {scene: sponge_to_tray, text: "Set the sponge down on the tray", object: sponge_0, reference: tray_0, relation: "on", tags: [heldout2]}
  - {scene: sponge_to_tray, text: "Put the sponge on the tray next to the cup", object: sponge_0, reference: tray_0, relation: "on", tags: [heldout2]}
  - {scene: sponge_to_tray, text: "Place the green and yellow sponge on the tray", object: sponge_0, reference: tray_0, relation: "on", tags: [heldout2]}
  - {scene: sponge_to_tray, text: "Put the soap behind the sponge", object: soap_0, reference: sponge_0, relation: behind, tags: [heldout2]}
  - {scene: sponge_to_tray, text: "Move the tray", error: true, tags: [heldout2, negative, no_goal]}
  - {scene: sponge_to_tray, text: "Put the sponge in the cup", object: sponge_0, reference: cup_0, relation: inside, tags: [heldout2]}
  - {scene: sponge_to_tray, text: "Place the sponge at the center of the tray", object: sponge_0, reference: tray_0, relation: inside, tags: [heldout2]}
  - {scene: mugs, text: "Put the red mug between the plate and the cube", error: true, tags: [heldout2, negative, unsupported]}
  - {scene: mugs, text: "Put the cube on the plate, then put the red mug next to it", error: true, tags: [heldout2, negative, two_objects]}
  - {scene: mugs, text: "Put the blue mug behind the red one", object: mug_1, reference: mug_0, relation: behind, tags: [heldout2]}
  - {scene: mugs, text: "Hand me the red mug", error: true, tags: [heldout2, negative, no_goal]}
  - {scene: boxes, text: "Put the ball in the larger of the two boxes", object: ball_0, reference: box_0, relation: inside, tags: [heldout2]}
  - {scene: boxes, text: "Drop the block into the box that is smaller", object: block_0, reference: box_1, relation: inside, tags: [heldout2]}
  - {scene: boxes, text: "Put the ball to the left of the block", object: ball_0, reference: block_0, relation: left_of, tags: [heldout2]}
  - {scene: cubes, text: "Put the green cube between the red and blue cubes", error: true, tags: [heldout2, negative, unsupported]}
  - {scene: cubes, text: "Stack the blue cube onto the red cube", object: cube_2, reference: cube_0, relation: "on", tags: [heldout2]}
  - {scene: cubes, text: "Put the cube on the far left into the bowl", object: cube_0, reference: bowl_0, relation: inside, tags: [heldout2]}
  - {scene: kitchen, text: "Put the banana next to the apple", object: banana_0, reference: apple_0, relation: next_to, tags: [heldout2]}
  - {scene: kitchen, text: "Put the apple in the bowl, away from the banana", object: apple_0, reference: bowl_0, relation: inside, tags: [heldout2]}
  - {scene: kitchen, text: "Put the black mug on the plate", object: mug_0, reference: plate_0, relation: "on", tags: [heldout2]}
  - {scene: kitchen, text: "Put the yellow banana in the blue bowl", object: banana_0, reference: bowl_0, relation: inside, tags: [heldout2]}
  - {scene: desk, text: "Put the notebook under the stapler", error: true, tags: [heldout2, negative, unsupported]}
  - {scene: desk, text: "Drop the marker in the basket on the right", object: marker_0, reference: basket_0, relation: inside, tags: [heldout2]}
  - {scene: desk, text: "Put the stapler to the right of the marker", object: stapler_0, reference: marker_0, relation: right_of, tags: [heldout2]}
