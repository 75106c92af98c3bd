# env=household: procedural household rooms rendered RGB-D with MuJoCo (docs/household.md).
name: household
suite: paper            # paper (15 rooms x 2 targets) | large (100 x 3) | big (64x64 houses) | smoke
scene_files: null       # JSON scene files or a directory of them, instead of a suite
targets_per_scene: 2    # with scene_files
width: 320              # image size: a 0.1 m mug spans ~4 px at 4 m with 90 deg
height: 240
hfov_deg: 90.0          # = the fan's field of view
camera_height: 1.1      # metres
pitch_deg: 20.0         # tilted down
depth_noise: 0.0        # depth std = depth_noise * z (m)
rgb_noise: 0.0          # pixel noise std (0..255)
segmentation: true      # ground-truth instance masks in every frame (a second render pass)
fan: ${fan}             # targets only where some reachable pose can see them
depth_camera: null      # a separate depth camera: {width, height, hfov_deg, offset: [right, down, forward] m}
