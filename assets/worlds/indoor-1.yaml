# Indoor trajectory 1 of the paper (65 m): an office floor with a rectangular loop of 1.35 m
# hallways lined on both sides by repetitive cubicles (two periods, so the walls alias),
# carpet with one tiled leg, four 90 degree left turns.
format: evtr-world/1
name: indoor-1
description: 65 m loop of 1.35 m office hallways, cubicles both sides, carpet and tile, four 90 degree turns
seed: 201
lighting: {preset: day}
ceiling: {height_m: 2.6, texture: ceiling}
textures:
  cubicle_a: {kind: cubicle, seed: 31, mean: 0.50, contrast: 0.70, period_m: 1.6}
  cubicle_b: {kind: cubicle, seed: 32, mean: 0.45, contrast: 0.60, period_m: 2.4}
floor:
  default: carpet
corridors:
  - path: [[0, 0], [20, 0], [20, 12.5], [0, 12.5]]
    closed: true
    width_m: 1.35
    height_m: 2.6
    texture_left: cubicle_a
    texture_right: cubicle_b
  # the tiled leg (floor only)
  - {path: [[20, 0], [20, 12.5]], width_m: 1.35, left: false, right: false, surface: tile}
routes:
  loop:
    start: [1.5, 0, 0]
    speed_mps: 0.6
    turn_radps: 0.6
    steps: [[20, 0], [20, 12.5], [0, 12.5], [0, 0], [1.5, 0]]
