"""Contact under load: the gear from assembly to its rated torque (docs/contact.md).

The public names are ``swgjax.Contact``, ``swgjax.Rating``, ``swgjax.load_curve`` and its
results ``swgjax.LoadCurve`` and ``swgjax.Preload``; the reduced model's are
``swgjax.reduced_contact`` (``swgjax.ReducedContact``), ``swgjax.reduced_gaps``,
``swgjax.reduced_state`` (``swgjax.ReducedState``) and ``swgjax.reduced_rating``
(``swgjax.ReducedRating``).
"""
