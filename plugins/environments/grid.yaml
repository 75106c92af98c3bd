name: grid
maps: []          # text map files; empty: seeded generated rooms
width: 16
height: 16
n_tasks: 30
furniture: 4
fan: ${fan}       # the same fan the core plans with, to pick visible targets
