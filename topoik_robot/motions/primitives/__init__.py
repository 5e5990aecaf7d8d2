"""The key specs of the embedded motion library, one module per scene kind.

Each ``<kind>_primitives(variation, author)`` returns the kind's primitives (name, key
specs, frames per segment) for one seeded :class:`~..authoring.Variation`; the specs are
data for :class:`~..authoring.KeyAuthor` (their keys: :mod:`..authoring`). Placement:
``basic`` keys stand at the origin (the library normalizes them); ``chair`` and
``ladder`` keys are placed in their scene.
"""

from .basic import basic_primitives
from .chair import chair_primitives
from .ladder import ladder_primitives

__all__ = ["basic_primitives", "chair_primitives", "ladder_primitives"]
