"""The vocabulary of the rule grounder: verbs, polite forms, prepositions, attributes.

Every multi-word entry is a tuple of lower-case tokens. The tables are data: extend them
to teach the grammar a new phrasing (see ``docs/grounding.md``).
"""

from __future__ import annotations


def _phrases(text: str) -> tuple[tuple[str, ...], ...]:
    """The phrases of ``text`` (separated by ``|``, across lines) as tuples of tokens, in order."""
    return tuple(tuple(p.split()) for p in text.replace("\n", " ").split("|") if p.strip())


# ----------------------------------------------------------------------------- framing

# Stripped repeatedly from the start of an instruction (longest first).
POLITE_PREFIXES: tuple[tuple[str, ...], ...] = _phrases("""
    would you be so kind as to | could you be so kind as to | be so kind as to | i would like you to |
    i would like to | i'd like you to | i'd like to | i want you to | i need you to |
    i'd love it if you could | i'd love it if you would | it would be great if you could |
    would you mind | do you mind | could you please | can you please | would you please |
    will you please | could you | can you | would you | will you | you should | you need to | you must |
    we need to | let's | lets | your task is to | the task is to | the goal is to | your job is to |
    go ahead and | try to | help me | please | pls | kindly | now | then | robot | hey | hi | ok | okay |
    just | carefully | gently | quickly | slowly | first | also | and | ,
""")

# Stripped repeatedly from the end.
POLITE_SUFFIXES: tuple[tuple[str, ...], ...] = _phrases("""
    if you can | if you could | if possible | if you don't mind | thank you | thanks | please | pls |
    for me | now | carefully | gently | quickly | slowly | right now | as well | too | ,
""")

# Words that carry no spatial meaning and are dropped wherever they occur between phrases.
FILLER: frozenset[str] = frozenset(
    "carefully gently quickly slowly softly safely neatly please kindly just then now also "
    "thanks so".split()
)

# ----------------------------------------------------------------------------- verbs

# Verbs that move the object to a goal (base forms and gerunds).
PLACE_VERBS: frozenset[str] = frozenset(
    """
    put putting place placing move moving drop dropping set setting lay laying transfer transferring
    bring bringing carry carrying stick sticking pop popping toss tossing throw throwing position
    positioning relocate relocating leave leaving stash stashing store storing deposit depositing
    load loading slide sliding shift shifting insert inserting pack packing rest resting arrange
    arranging lower lowering return returning get getting plonk plonking park parking stand standing
    dump dumping fit fitting tuck tucking keep keeping stow stowing
    """.split()
)

# Verbs that only pick the object up ("pick up X and put it in Y").
PICK_VERBS: frozenset[str] = frozenset(
    "pick picking grab grabbing take taking lift lifting grasp grasping seize seizing hold holding fetch fetching".split()
)
# "take"/"get"/"fetch" also move when followed directly by a goal ("take the apple to the bowl").
PICK_AND_MOVE_VERBS: frozenset[str] = frozenset("take taking get getting fetch fetching".split())

PARTICLES: frozenset[str] = frozenset("up down away back over off across".split())

# Copular words between the object and the goal ("the apple should go in the bowl").
COPULA: tuple[tuple[str, ...], ...] = _phrases("""
    should end up | should go | should be | needs to go | needs to be | has to go | has to be | must go |
    must be | ends up | end up | belongs | goes | go | is | be | to be
""")

# Sentence frames before the object ("make sure the apple is in the bowl").
OBJECT_FRAMES: tuple[tuple[str, ...], ...] = _phrases("""
    make sure that | make sure | ensure that | ensure | see that | i want | i need | i'd like | have
""")

PRONOUNS: frozenset[str] = frozenset("it that this them those these".split())

# ----------------------------------------------------------------------------- relations

# Relation phrases, longest match wins. Value: (kind, extra params). "default" means the
# reference's natural relation: inside a container, on a flat support, else near.
RELATION_PHRASES: dict[tuple[str, ...], tuple[str, dict]] = {}


def _rel(kind: str, phrases: str, **params) -> None:
    for p in phrases.split("|"):
        RELATION_PHRASES[tuple(p.split())] = (kind, dict(params))


_rel("inside", "in the middle of|in the center of|at the center of|at the middle of|into the middle of|into the center of|in the centre of", region="center")
_rel("inside", "inside of|inside|into|in|within|to the inside of|down into|in between the walls of")
_rel("on", "on top of|onto|on|upon|atop|on the top of|on to|on the surface of|over on")
_rel("next_to", "next to|beside|besides|alongside|by the side of|at the side of|right next to|directly next to|adjacent to|against")
_rel("near", "near to|near|close to|close by|nearby|by|around|in the vicinity of|not far from|closer to|towards|toward")
_rel("left_of", "to the left of|left of|on the left of|on the left side of|to the left side of|at the left of|on the left-hand side of|to the left-hand side of|leftward of")
_rel("right_of", "to the right of|right of|on the right of|on the right side of|to the right side of|at the right of|on the right-hand side of|to the right-hand side of|rightward of")
_rel("in_front_of", "in front of|ahead of|to the front of|at the front of|before")
_rel("behind", "behind|in back of|at the back of|to the back of|to the rear of|at the rear of|beyond")
_rel("aligned_with", "aligned with|aligned to|parallel to|parallel with|in line with|lined up with|in alignment with|oriented like|square with|oriented with")
_rel("away_from", "away from|far from|far away from|not near|not next to|clear of|apart from|well away from|at a distance from")
_rel("default", "to|at|over to|over|back to")
_rel("aligned_with", "along|lengthwise along|align it with|align it to|aligning it with|and align it with|orient it along|orient it like|rotate it to match|turn it to match|line it up with")

# Subject-only relations.
UPRIGHT_PHRASES: tuple[tuple[str, ...], ...] = tuple(
    tuple(p.split())
    for p in ["upright", "standing up", "standing upright", "right side up", "the right way up", "the right side up", "vertically", "standing", "on its base", "on its bottom"]
)

DIRECTIONAL_KINDS = frozenset({"left_of", "right_of", "in_front_of", "behind"})

# Regions of a reference (for "in the bowl, near the left edge").
REGION_PREPS: frozenset[str] = frozenset("near at by along against toward towards on in to close into".split())
REGION_NOUNS: frozenset[str] = frozenset("edge edges side part half end corner wall rim area section portion border".split())
REGION_DIRECTIONS: dict[str, str] = {
    "left": "left",
    "leftmost": "left",
    "right": "right",
    "rightmost": "right",
    "front": "front",
    "near": "front",
    "nearest": "front",
    "back": "back",
    "rear": "back",
    "far": "back",
    "farthest": "back",
    "furthest": "back",
}
CENTER_WORDS: frozenset[str] = frozenset("middle center centre".split())
# Words that name a place (a side, a direction, a part of a reference). One of them that the
# grammar did not understand makes the rule grounder refuse the instruction (it never acts on
# a relation the sentence did not ask for), unless it is a word of a scene object's name.
PLACE_WORDS: frozenset[str] = frozenset(
    set(REGION_DIRECTIONS) | set(REGION_NOUNS) | set(CENTER_WORDS)
    | set("left right front back rear top bottom underneath under below beneath above over inside outside between "
          "around behind beside across corner corners sides middle edge centre center left-hand right-hand upper lower "
          "far near north south east west".split())
)


def is_place_word(word: str) -> bool:
    """A word of ``PLACE_WORDS``, or a hyphenated compound of them ("back-left")."""
    return word in PLACE_WORDS or ("-" in word and all(p in PLACE_WORDS for p in word.split("-")))

# ----------------------------------------------------------------------------- noun phrases

DETERMINERS: frozenset[str] = frozenset("the a an this that my your our its some any one's".split())
GENERIC_HEADS: frozenset[str] = frozenset("one object thing item piece stuff".split())
PARTITIVES: frozenset[str] = frozenset("piece bit kind type sort bar roll chunk slice stick lump".split())
QUANTIFIERS: frozenset[str] = frozenset("all every each both everything several many two three four".split())
OTHER_WORDS: frozenset[str] = frozenset("other another second".split())

# Colour names to reference RGB in [0,1]: one or more prototypes each (plain, light, dark).
COLORS: dict[str, tuple[tuple[float, float, float], ...]] = {
    "red": ((0.85, 0.12, 0.12), (0.55, 0.05, 0.08), (0.95, 0.35, 0.3)),
    "green": ((0.15, 0.65, 0.2), (0.05, 0.35, 0.1), (0.5, 0.85, 0.45)),
    "blue": ((0.12, 0.25, 0.85), (0.05, 0.1, 0.45), (0.35, 0.55, 0.85)),
    "yellow": ((0.92, 0.85, 0.15), (0.98, 0.95, 0.5)),
    "orange": ((0.95, 0.5, 0.1), (0.85, 0.35, 0.05)),
    "purple": ((0.5, 0.2, 0.7), (0.3, 0.1, 0.45), (0.7, 0.5, 0.85)),
    "violet": ((0.5, 0.2, 0.7), (0.7, 0.5, 0.85)),
    "pink": ((0.95, 0.55, 0.7), (0.85, 0.25, 0.55)),
    "brown": ((0.5, 0.32, 0.17), (0.72, 0.55, 0.36), (0.35, 0.2, 0.1)),
    "black": ((0.05, 0.05, 0.05), (0.15, 0.15, 0.15)),
    "white": ((0.95, 0.95, 0.95), (0.88, 0.88, 0.84)),
    "gray": ((0.5, 0.5, 0.5), (0.3, 0.3, 0.32), (0.7, 0.7, 0.72)),
    "grey": ((0.5, 0.5, 0.5), (0.3, 0.3, 0.32), (0.7, 0.7, 0.72)),
    "silver": ((0.75, 0.75, 0.78),),
    "beige": ((0.85, 0.75, 0.6),),
    "tan": ((0.75, 0.6, 0.42),),
    "cyan": ((0.1, 0.8, 0.85),),
    "teal": ((0.1, 0.5, 0.5),),
}
# Names a colour may be seen as under the simulator's or a camera's lighting, with the weight
# their share of points counts for it: a white bowl in shade reads as gray.
COLOR_NEIGHBOURS: dict[str, dict[str, float]] = {
    "white": {"silver": 0.8, "gray": 0.6, "beige": 0.5},
    "gray": {"silver": 1.0, "white": 0.6, "black": 0.5},
    "silver": {"gray": 1.0, "white": 0.8},
    "black": {"gray": 0.5},
    "brown": {"tan": 1.0, "orange": 0.5, "beige": 0.5},
    "tan": {"brown": 1.0, "beige": 1.0},
    "beige": {"tan": 1.0, "white": 0.5},
    "orange": {"brown": 0.5},
    "cyan": {"teal": 1.0, "blue": 0.5},
    "teal": {"cyan": 1.0, "green": 0.5},
}
COLOR_MODIFIERS: frozenset[str] = frozenset("dark light bright pale deep".split())
COLOR_SUFFIXES = ("ish", "-ish", "-colored", "-coloured")

# Size words: (measure, +1 larger / -1 smaller).
SIZES: dict[str, tuple[str, int]] = {}
for _w in "big bigger biggest large larger largest huge giant".split():
    SIZES[_w] = ("volume", +1)
for _w in "small smaller smallest little tiny mini".split():
    SIZES[_w] = ("volume", -1)
for _w in "tall taller tallest high higher highest".split():
    SIZES[_w] = ("height", +1)
for _w in "short shorter shortest low lower lowest".split():
    SIZES[_w] = ("height", -1)
for _w in "wide wider widest long longer longest".split():
    SIZES[_w] = ("width", +1)
for _w in "narrow narrower narrowest".split():
    SIZES[_w] = ("width", -1)

# Position words (robot frame: x forward away from the robot, y to the robot's left).
POSITIONS: dict[str, str] = {
    "left": "left",
    "leftmost": "left",
    "left-hand": "left",
    "right": "right",
    "rightmost": "right",
    "right-hand": "right",
    "front": "front",
    "nearest": "front",
    "nearer": "front",
    "closest": "front",
    "closer": "front",
    "back": "back",
    "rear": "back",
    "far": "back",
    "farther": "back",
    "farthest": "back",
    "further": "back",
    "furthest": "back",
    "distant": "back",
    "middle": "middle",
    "center": "middle",
    "central": "middle",
    "centre": "middle",
}

# Adjectives that describe but do not discriminate here (dropped from the head).
NEUTRAL_ADJECTIVES: frozenset[str] = frozenset(
    "open empty clean dirty shallow deep round square flat plastic wooden metal ceramic cardboard "
    "kitchen new old fresh ripe whole nice little pretty same".split()
)

# ----------------------------------------------------------------------------- objects

# Extra names for labels, used alongside the text embeddings. Configurable per grounder.
DEFAULT_ALIASES: dict[str, list[str]] = {
    "cutter": ["utility knife", "box cutter"],
    "sponge": ["scrubber", "scouring pad"],
    "mug": ["cup", "coffee mug"],
    "cup": ["mug"],
    "cube": ["block"],
    "block": ["cube"],
    "box": ["carton", "cardboard box"],
    "eraser": ["rubber"],
}

# Concrete object names that the rule grounder recognises as naming *something else* when
# the scene has no object of that name (open-set rejection: "the banana" in a scene with an
# apple is an error, not the apple). Category words (fruit, dish, container, tool) are
# deliberately absent: they are matched to the scene by embedding similarity.
KNOWN_OBJECT_NAMES: tuple[str, ...] = tuple(
    """
    apple banana orange pear lemon lime peach plum grape grapes strawberry cherry melon watermelon
    pineapple mango kiwi avocado tomato potato onion carrot cucumber pepper eggplant broccoli lettuce
    corn mushroom garlic bread sandwich donut cake cookie egg cheese pizza
    bowl plate cup mug glass bottle jar can pot pan kettle teapot saucer spoon fork knife chopsticks
    spatula ladle whisk colander
    box crate basket bin bucket bag backpack suitcase drawer shelf cabinet tray
    cube block brick ball toy doll puzzle dice marble
    sponge towel rag cloth napkin tissue soap brush toothbrush comb
    phone laptop keyboard mouse remote controller camera headphones charger cable battery calculator
    book notebook pen pencil marker eraser ruler scissors stapler tape glue paper envelope folder
    hammer screwdriver wrench pliers drill saw nail screw bolt
    shoe sock hat glove shirt wallet key keys watch glasses sunglasses ring
    lamp candle clock vase flower plant rock stone shell
    car truck train plane boat bike bicycle
    chair table desk sofa bed pillow blanket
    dog cat bird fish horse
    lid cap cork straw coaster frisbee
    """.split()
)

# Category words: a scene name like "fruit" (a synonym of the apple) does not make a specific
# name ("pear") acceptable for that object.
CATEGORY_WORDS: frozenset[str] = frozenset(
    """
    fruit fruits vegetable vegetables food produce snack dish dishes container receptacle vessel tool
    tools utensil utensils object thing item toy stationery kitchenware tableware crockery cutlery
    furniture appliance device gadget supply supplies
    """.split()
)

# Words before a position that only strengthen it ("the far left", "the very back").
INTENSIFIERS: frozenset[str] = frozenset("far very extreme outer".split())

# Parts of an object named with a possessive ("parallel to its long side").
PART_NOUNS: frozenset[str] = frozenset("side edge edges axis wall rim length width end face".split())
