# Outdoor trajectory 3 of the paper (381 m), at night: a paved loop around a campus block lit
# by street lamps every 15 m, grass, trees, dark texture-poor walls, three 1.1 m transition
# points. The event camera uses its night preset (more shot noise, noisier thresholds).
format: evtr-world/1
name: outdoor-3
description: 381 m paved campus loop at night under street lamps, grass, trees, three 1.1 m transition points
seed: 303
lighting:
  preset: night
  lamps:
    - {at: [5, 2.2], intensity: 0.8, radius_m: 4, repeat: {count: 7, step: [15, 0]}}
    - {at: [107.8, 5], intensity: 0.8, radius_m: 4, repeat: {count: 5, step: [0, 15]}}
    - {at: [105, 77.8], intensity: 0.8, radius_m: 4, repeat: {count: 7, step: [-15, 0]}}
    - {at: [2.2, 75], intensity: 0.8, radius_m: 4, repeat: {count: 5, step: [0, -15]}}
wind: {sway_m: 0.03, frequency_hz: 0.8}
textures:
  facade_a: {kind: facade, seed: 81, mean: 0.60, contrast: 0.15, period_m: 3.0}
  wall_plain: {kind: plain, seed: 82, mean: 0.70, contrast: 0.05}
  planter: {kind: noise, seed: 83, mean: 0.35, contrast: 0.5, scale_m: 0.08}
floor:
  default: grass
corridors:
  - {path: [[0, 0], [110, 0], [110, 80], [0, 80]], closed: true, width_m: 2.5, left: false, right: false, surface: paving}
walls:
  - {polyline: [[10, 10], [100, 10], [100, 70], [10, 70]], closed: true, height_m: 15, texture: facade_a}
  - {from: [-15, -12], to: [125, -12], height_m: 10, texture: wall_plain}
  - {from: [122, -15], to: [122, 95], height_m: 12, texture: facade_a}
  - {from: [-15, 92], to: [125, 92], height_m: 10, texture: wall_plain}
  - {from: [-12, -15], to: [-12, 95], height_m: 10, texture: facade_a}
props:
  - {type: tree, center: [8, -3.5], height_m: 6, repeat: {count: 10, step: [11, 0]}}
  - {type: tree, center: [113.5, 8], height_m: 6, repeat: {count: 7, step: [0, 11]}}
  - {type: tree, center: [102, 83.5], height_m: 6, repeat: {count: 10, step: [-11, 0]}}
  - {type: tree, center: [-3.5, 72], height_m: 6, repeat: {count: 7, step: [0, -11]}}
  - {type: box, center: [55, 0.85], size: [1.0, 0.6], height_m: 0.8, texture: planter}
  - {type: box, center: [55, -0.85], size: [1.0, 0.6], height_m: 0.8, texture: planter}
  - {type: box, center: [110.85, 40], size: [0.6, 1.0], height_m: 0.8, texture: planter}
  - {type: box, center: [109.15, 40], size: [0.6, 1.0], height_m: 0.8, texture: planter}
  - {type: box, center: [55, 80.85], size: [1.0, 0.6], height_m: 0.8, texture: planter}
  - {type: box, center: [55, 79.15], size: [1.0, 0.6], height_m: 0.8, texture: planter}
distractors:
  - {path: [[20, -2.2], [90, -2.2]], speed_mps: 1.2, start_s: 10}
routes:
  loop:
    start: [-1, 0, 0]
    speed_mps: 1.0
    turn_radps: 0.6
    steps: [[110, 0], [110, 80], [0, 80], [0, 0]]
