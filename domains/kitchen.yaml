# yaml-language-server: $schema=domain.schema.json
#
# A home kitchen of 70 staple pantry items (thesis chapter 3, 3.4.1; docs/context.md): the person
# asks for ingredients in a recipe's order, and what was handed over before predicts what comes next.
#
# The items are the corpus's most frequent pantry names (basics, herbs and spices, as chapter 3's
# pantry came from "How to Cook Everything"), with the words a cook says for them, singular and
# plural: three sugars, two flours, two salts, three peppers (and a hot pepper sauce), three oils,
# three vinegars, three creams. The context counts beside this file were fitted with
#
#   deixis context fit ../shared/data/recipes/normalized.jsonl --domain domains/kitchen.yaml \
#       -o domains/kitchen.counts.json --holdout 0.1
#
# (run from the repository's root, the recipe corpus of ../shared/data/recipes/README.md); the
# recipes whose id hashes into the last 10 % are held out of the counts, and their item sequences
# are in kitchen.heldout.txt for `deixis study kitchen`.
#
# Frame (docs/domains.md): metres; z = 0 is the counter top (0.9 m above the floor), directly below
# the robot's face; x to the robot's right along the wall, y away from the wall towards the person,
# z up. The robot stands at the left end of the wall; the layout is ours (the thesis gives none).
name: kitchen
description: >-
  Chapter 3's kitchen: 70 staple ingredients on four pantry shelves, a fridge door and a produce
  basket; requests come in a recipe's order, and a bigram model of recipes gives every request
  its prior from the last item handed over.

items:
  # top shelf: herbs, sweet and dry goods
  - {id: oregano, name: dried oregano, words: [oregano, dried, herb]}
  - {id: basil, words: [basil, herb]}
  - {id: thyme, name: dried thyme, words: [thyme, dried, herb]}
  - {id: rosemary, name: dried rosemary, words: [rosemary, dried, herb]}
  - {id: dill, name: dill weed, words: [dill, weed, dried, herb]}
  - {id: bay_leaf, name: bay leaves, words: [bay, leaf, leaves, herb]}
  - {id: italian_seasoning, name: italian seasoning, words: [italian, seasoning, herbs]}
  - {id: parsley, words: [parsley, flat-leaf, italian, herb]}
  - {id: cilantro, words: [cilantro, coriander, herb]}
  - {id: mint, words: [mint, leaves, herb]}
  - {id: honey, words: [honey]}
  - {id: maple_syrup, name: maple syrup, words: [syrup, maple]}
  - {id: oats, name: rolled oats, words: [oats, oat, rolled, oatmeal]}
  # second shelf: ground spices and blends
  - {id: cinnamon, name: ground cinnamon, words: [cinnamon, ground]}
  - {id: nutmeg, name: ground nutmeg, words: [nutmeg, ground]}
  - {id: ginger, name: ground ginger, words: [ginger, ground]}
  - {id: cloves, name: ground cloves, words: [cloves, clove, ground]}
  - {id: allspice, name: ground allspice, words: [allspice, ground]}
  - {id: cumin, name: ground cumin, words: [cumin, ground]}
  - {id: coriander, name: ground coriander, words: [coriander, ground]}
  - {id: turmeric, name: ground turmeric, words: [turmeric, ground]}
  - {id: curry_powder, name: curry powder, words: [curry, powder]}
  - {id: chili_powder, name: chili powder, words: [chili, powder]}
  - {id: paprika, name: sweet paprika, words: [paprika, sweet]}
  - {id: smoked_paprika, name: smoked paprika, words: [paprika, smoked]}
  - {id: cayenne_pepper, name: cayenne pepper, words: [cayenne, pepper]}
  - {id: red_pepper_flakes, name: red pepper flakes, words: [pepper, flakes, red, chili]}
  # third shelf: salt, pepper, powders, extracts
  - {id: salt, words: [salt, table]}
  - {id: kosher_salt, name: kosher salt, words: [salt, kosher, coarse]}
  - {id: black_pepper, name: black pepper, words: [pepper, black, peppercorns]}
  - {id: garlic_powder, name: garlic powder, words: [garlic, powder]}
  - {id: onion_powder, name: onion powder, words: [onion, powder]}
  - {id: baking_powder, name: baking powder, words: [baking, powder]}
  - {id: baking_soda, name: baking soda, words: [baking, soda, bicarbonate]}
  - {id: cornstarch, words: [cornstarch, starch, cornflour]}
  - {id: yeast, name: active dry yeast, words: [yeast, active, baking]}
  - {id: vanilla_extract, name: vanilla extract, words: [vanilla, extract]}
  - {id: almond_extract, name: almond extract, words: [almond, extract]}
  - {id: cocoa_powder, name: cocoa powder, words: [cocoa, powder, chocolate, unsweetened]}
  - {id: chocolate_chips, name: chocolate chips, words: [chocolate, chips, chip, semisweet]}
  - {id: tomato_paste, name: tomato paste, words: [tomato, paste]}
  # bottom shelf: flours, sugars, oils, vinegars, sauces
  - {id: flour, name: all-purpose flour, words: [flour, all-purpose, plain]}
  - {id: whole_wheat_flour, name: whole wheat flour, words: [flour, wheat, whole, wholemeal]}
  - {id: white_sugar, name: white sugar, words: [sugar, white, granulated]}
  - {id: brown_sugar, name: brown sugar, words: [sugar, brown]}
  - {id: powdered_sugar, name: powdered sugar, words: [sugar, powdered, confectioners, icing]}
  - {id: olive_oil, name: olive oil, words: [oil, olive]}
  - {id: vegetable_oil, name: vegetable oil, words: [oil, vegetable, canola]}
  - {id: sesame_oil, name: sesame oil, words: [oil, sesame]}
  - {id: white_vinegar, name: white vinegar, words: [vinegar, white, distilled]}
  - {id: cider_vinegar, name: apple cider vinegar, words: [vinegar, cider, apple]}
  - {id: balsamic_vinegar, name: balsamic vinegar, words: [vinegar, balsamic]}
  - {id: soy_sauce, name: soy sauce, words: [sauce, soy]}
  - {id: worcestershire_sauce, name: worcestershire sauce, words: [sauce, worcestershire]}
  - {id: hot_sauce, name: hot sauce, words: [sauce, hot, pepper, tabasco]}
  # fridge door, upper shelf: dairy
  - {id: butter, words: [butter]}
  - {id: eggs, words: [eggs, egg]}
  - {id: milk, words: [milk, whole]}
  - {id: heavy_cream, name: heavy cream, words: [cream, heavy, whipping]}
  - {id: sour_cream, name: sour cream, words: [cream, sour]}
  - {id: cream_cheese, name: cream cheese, words: [cheese, cream]}
  - {id: parmesan, name: parmesan cheese, words: [parmesan, cheese, parmigiano, reggiano]}
  # fridge door, lower shelf
  - {id: cheddar, name: cheddar cheese, words: [cheddar, cheese, sharp]}
  - {id: ketchup, words: [ketchup, catsup, tomato]}
  - {id: mustard, name: dijon mustard, words: [mustard, dijon]}
  - {id: chicken_broth, name: chicken broth, words: [broth, chicken, stock]}
  # produce basket
  - {id: onion, words: [onion, yellow, onions, white, red]}
  - {id: garlic, words: [garlic, clove, cloves]}
  - {id: lemon, words: [lemon, lemons, juice]}
  - {id: lime, words: [lime, limes, juice]}

layouts:
  pantry:
    description: >-
      A pantry wall of four shelves 35 cm apart (items 16 cm apart, 14 to a shelf), and beside it
      a fridge door of two shelves and a produce basket (items 10 cm apart). The person stands
      1.6 m from the wall, in front of the pantry's middle, and points with the right hand.
    items:
      oregano: [0.30, -0.35, 0.90]
      basil: [0.46, -0.35, 0.90]
      thyme: [0.62, -0.35, 0.90]
      rosemary: [0.78, -0.35, 0.90]
      dill: [0.94, -0.35, 0.90]
      bay_leaf: [1.10, -0.35, 0.90]
      italian_seasoning: [1.26, -0.35, 0.90]
      parsley: [1.42, -0.35, 0.90]
      cilantro: [1.58, -0.35, 0.90]
      mint: [1.74, -0.35, 0.90]
      honey: [1.90, -0.35, 0.90]
      maple_syrup: [2.06, -0.35, 0.90]
      oats: [2.22, -0.35, 0.90]
      cinnamon: [0.30, -0.35, 0.55]
      nutmeg: [0.46, -0.35, 0.55]
      ginger: [0.62, -0.35, 0.55]
      cloves: [0.78, -0.35, 0.55]
      allspice: [0.94, -0.35, 0.55]
      cumin: [1.10, -0.35, 0.55]
      coriander: [1.26, -0.35, 0.55]
      turmeric: [1.42, -0.35, 0.55]
      curry_powder: [1.58, -0.35, 0.55]
      chili_powder: [1.74, -0.35, 0.55]
      paprika: [1.90, -0.35, 0.55]
      smoked_paprika: [2.06, -0.35, 0.55]
      cayenne_pepper: [2.22, -0.35, 0.55]
      red_pepper_flakes: [2.38, -0.35, 0.55]
      salt: [0.30, -0.35, 0.20]
      kosher_salt: [0.46, -0.35, 0.20]
      black_pepper: [0.62, -0.35, 0.20]
      garlic_powder: [0.78, -0.35, 0.20]
      onion_powder: [0.94, -0.35, 0.20]
      baking_powder: [1.10, -0.35, 0.20]
      baking_soda: [1.26, -0.35, 0.20]
      cornstarch: [1.42, -0.35, 0.20]
      yeast: [1.58, -0.35, 0.20]
      vanilla_extract: [1.74, -0.35, 0.20]
      almond_extract: [1.90, -0.35, 0.20]
      cocoa_powder: [2.06, -0.35, 0.20]
      chocolate_chips: [2.22, -0.35, 0.20]
      tomato_paste: [2.38, -0.35, 0.20]
      flour: [0.30, -0.35, -0.15]
      whole_wheat_flour: [0.46, -0.35, -0.15]
      white_sugar: [0.62, -0.35, -0.15]
      brown_sugar: [0.78, -0.35, -0.15]
      powdered_sugar: [0.94, -0.35, -0.15]
      olive_oil: [1.10, -0.35, -0.15]
      vegetable_oil: [1.26, -0.35, -0.15]
      sesame_oil: [1.42, -0.35, -0.15]
      white_vinegar: [1.58, -0.35, -0.15]
      cider_vinegar: [1.74, -0.35, -0.15]
      balsamic_vinegar: [1.90, -0.35, -0.15]
      soy_sauce: [2.06, -0.35, -0.15]
      worcestershire_sauce: [2.22, -0.35, -0.15]
      hot_sauce: [2.38, -0.35, -0.15]
      butter: [2.70, -0.25, 0.55]
      eggs: [2.80, -0.25, 0.55]
      milk: [2.90, -0.25, 0.55]
      heavy_cream: [3.00, -0.25, 0.55]
      sour_cream: [3.10, -0.25, 0.55]
      cream_cheese: [3.20, -0.25, 0.55]
      parmesan: [3.30, -0.25, 0.55]
      cheddar: [2.70, -0.25, 0.20]
      ketchup: [2.80, -0.25, 0.20]
      mustard: [2.90, -0.25, 0.20]
      chicken_broth: [3.00, -0.25, 0.20]
      onion: [2.70, -0.25, -0.15]
      garlic: [2.80, -0.25, -0.15]
      lemon: [2.90, -0.25, -0.15]
      lime: [3.00, -0.25, -0.15]
    person:
      head: [1.60, 1.60, 0.75]
      hand: [1.42, 1.25, 0.30]
      elbow: [1.45, 1.45, 0.15]
    robot:
      face: [0.0, 0.0, 0.70]

modalities:
  # The unigram bag of words (eq. 3.6, 4.5). alpha weighs a word as FETCH's 0.2 does over its
  # 15 words: alpha * |words| / |vocab(i)| = 0.6 (here 0.01 * ~130 / ~2.5).
  language: {model: unigram, alpha: 0.01, p_l: 0.95}
  response: {model: pvd, p_r: 0.6, p_rc: 0.999}
  # A hand ray (7.3.2) with PVD's spread widened to the shelf (16 cm at 1.6 m is 0.1 rad).
  gesture: {sigma: 0.1, p_g: 0.3, threshold: 0.3, origin: hand}

feedback:
  point: {enabled: true, reward: -6.0, duration_s: 2.5}
  speak: {enabled: true, reward: -3.0, duration_s: 1.5}
actions:
  wait: {reward: -1.0, duration_s: 0.5}
  pick: {reward_correct: 10.0, reward_wrong: -12.5, duration_s: 0.0}

# Between requests: the bigram of the recipe corpus (eq. 3.9), smoothed (docs/context.md);
# within a request the desired item stays fixed.
transition: {name: bigram, counts: kitchen.counts.json, within: static}
policy: {name: sparse-sampling, depth: 2, width: 10}
