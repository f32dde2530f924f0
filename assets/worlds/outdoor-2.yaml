# Outdoor trajectory 2 of the paper (223 m): campus paths between buildings, over paving, a
# tiled plaza and grass; two left and two right turns; texture-poor walls; trees; three 1.1 m
# transition points; pedestrians.
format: evtr-world/1
name: outdoor-2
description: 223 m campus route between buildings over paving, tiles and grass, three 1.1 m transition points, day
seed: 302
lighting: {preset: day}
wind: {sway_m: 0.03, frequency_hz: 0.8}
textures:
  facade_a: {kind: facade, seed: 71, mean: 0.62, contrast: 0.15, period_m: 3.0}
  facade_b: {kind: facade, seed: 72, mean: 0.55, contrast: 0.12, period_m: 4.0}
  wall_plain: {kind: plain, seed: 73, mean: 0.72, contrast: 0.05}
  planter: {kind: noise, seed: 74, mean: 0.35, contrast: 0.5, scale_m: 0.08}
floor:
  default: grass
  regions:
    - {surface: tile, rect: [17, 37, 63, 43]}
corridors:
  - {path: [[0, 0], [60, 0], [60, 40], [20, 40], [20, 80], [63, 80]], width_m: 2.2, left: false, right: false, surface: paving}
walls:
  - {from: [-5, -8], to: [68, -8], height_m: 10, texture: facade_a}
  - {polyline: [[8, 8], [52, 8], [52, 32], [8, 32]], closed: true, height_m: 14, texture: wall_plain}
  - {polyline: [[28, 48], [70, 48], [70, 72], [28, 72]], closed: true, height_m: 12, texture: facade_b}
  - {from: [12, 35], to: [12, 90], height_m: 8, texture: wall_plain}
  - {from: [10, 90], to: [75, 90], height_m: 10, texture: facade_a}
  - {from: [68, -8], to: [68, 44], height_m: 8, texture: wall_plain}
props:
  - {type: tree, center: [5, 3.5], height_m: 6, repeat: {count: 8, step: [7, 0]}}
  - {type: tree, center: [64, 5], height_m: 6, repeat: {count: 6, step: [0, 6]}}
  - {type: tree, center: [55, 44.5], height_m: 5, repeat: {count: 6, step: [-6, 0]}}
  - {type: tree, center: [16, 45], height_m: 6, repeat: {count: 6, step: [0, 6]}}
  - {type: tree, center: [25, 76.5], height_m: 6, repeat: {count: 6, step: [7, 0]}}
  - {type: box, center: [40, 0.85], size: [1.0, 0.6], height_m: 0.8, texture: planter}
  - {type: box, center: [40, -0.85], size: [1.0, 0.6], height_m: 0.8, texture: planter}
  - {type: box, center: [20.85, 60], size: [0.6, 1.0], height_m: 0.8, texture: planter}
  - {type: box, center: [19.15, 60], size: [0.6, 1.0], height_m: 0.8, texture: planter}
  - {type: box, center: [45, 80.85], size: [1.0, 0.6], height_m: 0.8, texture: planter}
  - {type: box, center: [45, 79.15], size: [1.0, 0.6], height_m: 0.8, texture: planter}
distractors:
  - {path: [[2, -2.0], [58, -2.0]], speed_mps: 1.3, start_s: 3}
  - {path: [[58, 38], [22, 38]], speed_mps: 1.1, start_s: 40}
  - {path: [[23, 78], [60, 78]], speed_mps: 1.4, start_s: 120}
routes:
  main:
    start: [0, 0, 0]
    speed_mps: 1.2
    turn_radps: 0.6
    steps: [[60, 0], [60, 40], [20, 40], [20, 80], [63, 80]]
