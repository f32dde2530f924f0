# Outdoor trajectory 1 of the paper (120 m): a paved path around a campus building, grass
# either side, trees outside the loop, texture-poor building walls, two 1.1 m transition points
# between planters, a pedestrian.
format: evtr-world/1
name: outdoor-1
description: 120 m paved loop around a campus building, grass, trees, two 1.1 m transition points, day
seed: 301
lighting: {preset: day}
wind: {sway_m: 0.03, frequency_hz: 0.8}
textures:
  facade_a: {kind: facade, seed: 61, mean: 0.62, contrast: 0.15, period_m: 3.0}
  wall_plain: {kind: plain, seed: 62, mean: 0.72, contrast: 0.05}
  planter: {kind: noise, seed: 63, mean: 0.35, contrast: 0.5, scale_m: 0.08}
floor:
  default: grass
corridors:
  - {path: [[0, 0], [35, 0], [35, 25], [0, 25]], closed: true, width_m: 2.0, left: false, right: false, surface: paving}
walls:
  - {polyline: [[6, 6], [29, 6], [29, 19], [6, 19]], closed: true, height_m: 12, texture: facade_a}
  - {from: [-15, -14], to: [50, -14], height_m: 9, texture: wall_plain}
  - {from: [50, -14], to: [50, 40], height_m: 14, texture: facade_a}
  - {from: [-15, 40], to: [50, 40], height_m: 9, texture: wall_plain}
props:
  # trees outside the loop
  - {type: tree, center: [3, -3.2], height_m: 6, repeat: {count: 6, step: [6, 0]}}
  - {type: tree, center: [38.2, 3], height_m: 6, repeat: {count: 4, step: [0, 6]}}
  - {type: tree, center: [32, 28.2], height_m: 6, repeat: {count: 6, step: [-6, 0]}}
  - {type: tree, center: [-3.2, 22], height_m: 6, repeat: {count: 4, step: [0, -6]}}
  # transition points: planters leaving a 1.1 m gap
  - {type: box, center: [17.5, 0.85], size: [1.0, 0.6], height_m: 0.8, texture: planter}
  - {type: box, center: [17.5, -0.85], size: [1.0, 0.6], height_m: 0.8, texture: planter}
  - {type: box, center: [35.85, 12.5], size: [0.6, 1.0], height_m: 0.8, texture: planter}
  - {type: box, center: [34.15, 12.5], size: [0.6, 1.0], height_m: 0.8, texture: planter}
distractors:
  - {path: [[2, 2.0], [33, 2.0]], speed_mps: 1.3, start_s: 5}
routes:
  loop:
    start: [0, 0, 0]
    speed_mps: 1.0
    turn_radps: 0.6
    steps: [[35, 0], [35, 25], [0, 25], [0, 0]]
