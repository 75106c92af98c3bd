"""Generated mesh objects: every household category built from shape families, textured, measured, catalogued.

A seeded generator of training objects without a ceiling on variety (docs/household.md, "Generated objects").
Each object is a triangle mesh assembled from closed parts (:mod:`.mesh`: the mesh type, its measures and the
OBJ writer; :mod:`.surfaces`: revolved and lofted profiles, boxes, swept tubes), shaped by its category's
family (:mod:`.vessels`: mugs, cups, bowls, bottles, vases, cans, jars, pots and pans; :mod:`.things`: the
other categories), textured (:mod:`.textures`: flat colours, patterns, labels, printed text and crops of the
asset packs' train-split images) and catalogued (:mod:`.build`) with the colour words measured as the
catalogue measures them::

    python -m lcom_plugins.environments.household.shapes build --per-category N --seed S --out DIR \\
        [--categories mug,bowl]

writes ``DIR/<category>/*.obj`` + ``*.png`` and ``DIR/catalogue.json``; ``env.catalogue=DIR/catalogue.json``
puts the objects into scenes like any catalogued asset.
"""
