# Photos for benchmarks/bench_plates.py (its docstring has the command): other items than the main job's (seed 7), half of them without a plate.
dataset:
  seed: 7
  synthfood:
    items_per_category: 3
    photo:
      plate_probability: 0.5
