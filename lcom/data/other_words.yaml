# How people ask for things in other words, written by hand: a synonym or shade for the colour
# ("crimson", "navy"), another name for the thing ("stein", "wok"), a hypernym ("container", "piece of
# crockery"), an attribute the thing implies ("thing you sip from") or a brand-like name ("macbook", "nike").
# Never used in training: no word that stands here in place of a colour or a noun occurs in a training
# phrasing (lcom/detect/phrasing.py) or in a training object's name, and no canonical colour or category
# word occurs among its words (tests/detect/test_other_words.py).
# `python -m lcom.stats detector=<d> data=<dir> paraphrases=other_words` reports TPR on these phrasings
# beside the canonical expressions of the same looks (docs/household.md).
# {colour}: one of the colour's words; {noun}: one of the category's nouns. A noun or colour word listed
# under several categories or colours names each of them: a look is rewritten with it only when no other
# visible object is of one of those categories and colours ("the navy container" beside a blue box).
templates:
  # the generator's own sentence frames: only the words are new
  - "the {colour} {noun}"
  - "find the {colour} {noun}"
  - "where is the {colour} {noun}"
  - "can you find the {colour} {noun}"
  # and frames of people's own
  - "I'm after the {colour} {noun}"
  - "have you seen the {colour} {noun}"
  - "look around for the {colour} {noun}"
  - "I can't find the {colour} {noun}"
colours:
  red: [crimson, scarlet, ruby]
  green: [emerald, lime, jade]
  blue: [navy, cobalt, azure]
  yellow: [lemon, canary, mustard]
  orange: [tangerine, amber, pumpkin]
  purple: [violet, plum, lavender]
  pink: [rose, blush, fuchsia]
  white: [ivory, snowy, pearl]
  black: [ebony, jet, inky]
  brown: [chestnut, walnut, tan]
  grey: [silver, slate, ashen]
nouns:
  apple: [pippin, honeycrisp, snack, thing to eat]
  ball: [orb, plaything, thing you kick around]
  banana: [plantain, cavendish, snack, thing to eat]
  basket: [picnic carrier, container]
  book: [tome, volume, thing to read]
  bottle: [flask, carafe, container]
  bowl: [basin, thing you eat porridge out of, piece of crockery, container]
  box: [crate, container]
  caddy: [holder, container]
  can: [canister, heinz, container]
  carton: [tetra pak, container]
  clock: [timepiece, thing that tells the time]
  cup: [beaker, thing you sip from, piece of crockery, container]
  jar: [crock, canister, thing you keep pickles in, container]
  lamp: [lantern, luminaire, thing you read by]
  laptop: [macbook, chromebook, gadget]
  mug: [stein, thing you sip from, piece of crockery, container]
  pan: [wok, griddle, piece of cookware]
  pillow: [bolster, thing you rest your head on]
  plant: [ficus, greenery, thing that needs watering]
  plate: [piece of crockery, thing you serve dinner on]
  pot: [cauldron, dutch oven, piece of cookware, container]
  rack: [drainer, draining board]
  remote: [controller, zapper, gadget, thing that changes the channel]
  shoe: [loafer, footwear, nike]
  soap: [cleanser, toiletry, thing you wash with]
  teddy_bear: [cuddly animal, plaything, paddington]
  towel: [washcloth, flannel, thing you dry off with]
  tray: [salver, thing you carry breakfast on]
  vase: [urn, amphora, thing you put tulips in, container]
