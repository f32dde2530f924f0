# Indoor trajectory 3 of the paper (200 m): a 60 m x 40 m loop of 1.35 m office hallways with a
# full 360 degree in-place rotation on the first leg; cubicles of three periods; carpet and
# two tiled legs.
format: evtr-world/1
name: indoor-3
description: 200 m loop of 1.35 m office hallways with a 360 degree in-place rotation, carpet and tile
seed: 203
lighting: {preset: day}
ceiling: {height_m: 2.6, texture: ceiling}
textures:
  cubicle_a: {kind: cubicle, seed: 51, mean: 0.50, contrast: 0.70, period_m: 1.6}
  cubicle_b: {kind: cubicle, seed: 52, mean: 0.45, contrast: 0.60, period_m: 2.4}
floor:
  default: carpet
corridors:
  - path: [[0, 0], [60, 0], [60, 40], [0, 40]]
    closed: true
    width_m: 1.35
    height_m: 2.6
    texture_left: cubicle_a
    texture_right: cubicle_b
  - {path: [[60, 0], [60, 40], [0, 40]], width_m: 1.35, left: false, right: false, surface: tile}
routes:
  loop:
    start: [2, 0, 0]
    speed_mps: 1.0
    turn_radps: 0.6
    steps: [[30, 0], {turn_deg: 360}, [60, 0], [60, 40], [0, 40], [0, 0], [2, 0]]
