"""Old path of :mod:`ddmrc.book.fammdd_diagrams` (book-only code that ``import ddmrc`` does not load)."""
from ..book.fammdd_diagrams import __all__, change_of_variables, schematic, tuning_setup  # noqa: F401
