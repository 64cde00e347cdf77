"""The front end of a bare photo: what is in it, found rather than typed in.

- :mod:`.segmenter`: the food score of each feature-map cell; :mod:`.food_box`: each food's box
  on it (the prompt of GrabCut); :mod:`.food`: checks of any food mask;
- :mod:`.coins`: coins (reference objects of known size), each with a score;
- :mod:`.cards`: bank cards, the same way (quads in place of discs);
- :mod:`.category`: the food's category, top-k with probabilities, or unknown;
- :mod:`.logistic`: the (multinomial) logistic regression all of them are fitted with;
- :mod:`.embed`: the frozen encoder's crop embeddings and feature maps;
- :mod:`.fit`: fitting each on a run's sheets; :mod:`.given_or_found`: side files over finds.

Each part is trained by a rule of ``rules/find.smk`` on the run's training photos, and a file
that the user puts beside the photo overrides it.
"""
