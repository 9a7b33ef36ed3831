"""Number the sphinx-proof results of book/theorems.md as the thesis does.

sphinx-proof numbers theorems, lemmas, ... in sequence over the book (Theorem 1, 2, ...), but the
book refers to T's results by T's numbers.  The label carries that number, so this extension sets
the number of each labelled result from its label, after Sphinx has numbered them:

* ``thm-3-5`` -> Theorem 3.5, ``lem-4-1`` -> Lemma 4.1, ``def-2-1`` -> Definition 2.1,
  ``prop-4-1`` -> Proposition 4.1 (any ``<prefix>-<chapter>-<number>``);
* ``asm-a1`` -> Assumption A1.

Headings and every ``{prf:ref}`` (also from notebooks) then read "Theorem 3.5".  Results with
other labels keep Sphinx's number; ``:nonumber:`` results are left alone.
"""

import re

from sphinx.util import logging

logger = logging.getLogger(__name__)

_NUMBERED = re.compile(r"^[a-z]+-(\d+)-(\d+)$")
_LETTERED = re.compile(r"^asm-([a-z])(\d+)$")


def _number(label):
    m = _NUMBERED.match(label)
    if m:
        return int(m.group(1)), int(m.group(2))
    m = _LETTERED.match(label)
    if m:
        return (f"{m.group(1).upper()}{m.group(2)}",)
    return None


def renumber(app, env):
    """Handler of ``env-get-updated``, run after Sphinx's figure numbering (priority 900)."""
    changed = set()
    seen = {}
    for label, info in getattr(env, "proof_list", {}).items():
        if info.get("nonumber"):
            continue
        number = _number(label)
        if number is None:
            continue
        doc, countertype = info["docname"], info["countertype"]
        numbers = env.toc_fignumbers.get(doc, {}).get(countertype)
        if numbers is None or label not in numbers:
            continue            # the page is not in the toc (not numbered)
        key = (countertype, number)
        if key in seen and seen[key] != label:
            logger.warning(f"prf_tnumbers: '{label}' and '{seen[key]}' both become {countertype} "
                           f"{'.'.join(map(str, number))}; give one of them another label")
            continue
        seen[key] = label
        if numbers[label] != number:
            numbers[label] = number
            changed.add(doc)
    return sorted(changed)


def setup(app):
    app.setup_extension("sphinx_proof")
    app.connect("env-get-updated", renumber, priority=900)
    return {"version": "0.1", "parallel_read_safe": True, "parallel_write_safe": True}
