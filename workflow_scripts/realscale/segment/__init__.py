"""Photo -> food mask, and what guides it: the food box and the plate.

- ``segmenters``: ``segment(name, photo_path, ...)`` over a registry (provided, alpha, grabcut,
  sam), and the per-item job.
- ``grabcut``, ``sam``: the two that find the food; ``plates``: the plate under it; ``ellipse``:
  the ellipse fitted to a plate's outline (also the plate's scale in ``references``).
- ``masks`` (mask files and their check), ``boxes`` (box texts), ``config`` (the settings),
  ``image`` (the photo at the working size).

Nothing is imported here: a job that only reads masks or boxes loads neither cv2 nor scipy.
"""
