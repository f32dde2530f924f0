# Indoor trajectory 2 of the paper (100 m): an open route through 1.35 m office hallways with
# two left and two right 90 degree turns; cubicles both sides; carpet with tiled middle legs.
format: evtr-world/1
name: indoor-2
description: 100 m through 1.35 m office hallways, two left and two right 90 degree turns, carpet and tile
seed: 202
lighting: {preset: day}
ceiling: {height_m: 2.6, texture: ceiling}
textures:
  cubicle_a: {kind: cubicle, seed: 41, mean: 0.50, contrast: 0.70, period_m: 1.6}
  cubicle_b: {kind: cubicle, seed: 42, mean: 0.55, contrast: 0.65, period_m: 1.6}
  end_wall: {kind: noise, seed: 43, mean: 0.6, contrast: 0.3, scale_m: 0.4}
floor:
  default: carpet
corridors:
  - path: [[-1, 0], [30, 0], [30, 12], [12, 12], [12, 26], [39, 26]]
    width_m: 1.35
    height_m: 2.6
    texture_left: cubicle_a
    texture_right: cubicle_b
  - {path: [[30, 0], [30, 12], [12, 12]], width_m: 1.35, left: false, right: false, surface: tile}
walls:
  - {from: [-1, -0.675], to: [-1, 0.675], height_m: 2.6, texture: end_wall}
  - {from: [39, 25.325], to: [39, 26.675], height_m: 2.6, texture: end_wall}
routes:
  main:
    start: [0, 0, 0]
    speed_mps: 0.8
    turn_radps: 0.6
    steps: [[30, 0], [30, 12], [12, 12], [12, 26], [38, 26]]
