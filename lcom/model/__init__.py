"""The paper's mathematics: grid, fan region, camera and projection, g_L, the observation models, the exact
belief, the POMDP's parts and the metrics. Pure numpy; no I/O, no plugins; imports nothing else of lcom."""
