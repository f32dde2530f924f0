# Smoke world for CI: a 17 m L-shaped office hallway, 1.35 m wide, one 90 degree left turn,
# carpet then tile. Small enough that `evtr sim record` finishes in seconds.
format: evtr-world/1
name: smoke
description: L-shaped 1.35 m office hallway, 10 m + 7 m, carpet then tile
seed: 101
lighting: {preset: day}
ceiling: {height_m: 2.6, texture: ceiling}
floor:
  default: carpet
  regions:
    - {surface: tile, rect: [9.0, 0.7, 11.0, 9.0]}
corridors:
  - path: [[-1.0, 0.0], [10.0, 0.0], [10.0, 8.0]]
    width_m: 1.35
    height_m: 2.6
    texture: cubicle
walls:
  - {from: [-1.0, -0.675], to: [-1.0, 0.675], height_m: 2.6, texture: plain}
  - {from: [9.325, 8.0], to: [10.675, 8.0], height_m: 2.6, texture: plain}
routes:
  main:
    start: [0.0, 0.0, 0.0]
    speed_mps: 0.8
    turn_radps: 0.6
    steps:
      - [10.0, 0.0]
      - [10.0, 7.0]
