"""YAML recipes -> validated objects (the only importer of yaml besides record)."""

from smarig.recipe.loader import LoadedRecipe, apply_override, deep_merge, load_recipe, read_yaml
from smarig.recipe.schema import Recipe, known_modes, register_controller

__all__ = [
    "LoadedRecipe",
    "Recipe",
    "apply_override",
    "deep_merge",
    "known_modes",
    "load_recipe",
    "read_yaml",
    "register_controller",
]
import smarig.recipe.closed_loop  # noqa: F401
