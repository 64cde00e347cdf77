"""Estimating a user's own photo: volume (mL), energy (kcal) and a real-scale mesh.

The chain is the same as for test items (segment, reconstruct, render, embed, predict, scale);
this package holds the parts that only a user's photo needs: preparing it (:mod:`.prepare`),
reading what the user gave beside it (:mod:`.given`), the answer (:mod:`.answer`), its one-page
picture (:mod:`.figure`) and the table of every estimate (:mod:`.collect`). Each estimate job
imports only its own module: preparing a photo needs no torch, and only the figure matplotlib.
"""
