"""The front end of a bare photo: what is in it, found rather than typed in.

- :mod:`.coins`: coins (reference objects of known size), each with a score;
- :mod:`.category`: the food's category, top-k with probabilities, or unknown;
- :mod:`.logistic`: the (multinomial) logistic regression both are trained with.

Each part is trained by a rule of ``rules/find.smk`` on the run's training photos, and a file
that the user puts beside the photo overrides it.
"""
