# How people ask for things, written by hand: never produced by the household generator's
# templates (plugins/environments/household/language.py) and never used in training.
# `python -m lcom.stats detector=<d> data=<dir> paraphrases=shipped` reports
# TPR on these phrasings beside the canonical expressions of the same looks (docs/household.md).
# {colour}: one of the colour's words; {noun}: one of the category's nouns.
templates:
  - "my {colour} {noun}"
  - "where did I leave my {colour} {noun}"
  - "can you spot a {colour} {noun} somewhere here"
  - "I need the {noun} that is {colour}"
  - "please bring me that {colour} {noun}"
  - "help me find my {colour} {noun}"
  - "there should be a {colour} {noun} around"
  - "the {colour} coloured {noun}"
  - "search the room for a {colour} {noun}"
  - "is there a {colour} {noun} in here?"
  - "I'm looking for the {colour} {noun}"
  - "show me where the {colour} {noun} is"
  - "that {noun}, the {colour} one"
  - "{colour} {noun} please"
  - "locate my {colour} {noun}"
  - "go get the {colour} {noun} for me"
colours:
  red: [red]
  green: [green]
  blue: [blue]
  yellow: [yellow]
  orange: [orange]
  purple: [purple]
  pink: [pink]
  white: [white]
  black: [black]
  brown: [brown]
  grey: [grey, gray]
nouns:
  apple: [apple, piece of fruit]
  ball: [ball, toy ball]
  banana: [banana]
  basket: [basket, wicker basket]
  book: [book, paperback]
  bottle: [bottle, water bottle]
  bowl: [bowl, cereal bowl, dish]
  box: [box, cardboard box]
  caddy: [caddy, storage caddy]
  can: [can, tin]
  carton: [carton, juice carton, milk carton]
  clock: [clock, alarm clock]
  cup: [cup, drinking cup, tumbler]
  lamp: [lamp, reading light]
  laptop: [laptop, notebook computer]
  mug: [mug, coffee mug, coffee cup]
  pan: [pan, frying pan]
  pillow: [pillow, cushion]
  plant: [plant, potted plant]
  plate: [plate, dinner plate]
  pot: [pot, cooking pot]
  rack: [rack, dish rack]
  remote: [remote, tv remote, remote control]
  shoe: [shoe, sneaker]
  soap: [soap, bar of soap]
  teddy_bear: [teddy, stuffed bear, teddy bear]
  towel: [towel, hand towel]
  tray: [tray, serving tray]
  vase: [vase, flower vase]
