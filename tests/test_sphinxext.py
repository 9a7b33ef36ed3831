"""ddmrc.book.sphinxext: the book's sphinx-proof numbering (T's numbers from the labels)."""

from types import SimpleNamespace

from ddmrc.book import sphinxext as prf_tnumbers


def _env(labels):
    proof_list = {lab: {"docname": "book/theorems", "countertype": ct, "nonumber": nonumber}
                  for lab, ct, nonumber in labels}
    fignumbers = {}
    for i, (lab, ct, nonumber) in enumerate(labels):
        if not nonumber:
            fignumbers.setdefault(ct, {})[lab] = (i + 1,)
    return SimpleNamespace(proof_list=proof_list, toc_fignumbers={"book/theorems": fignumbers})


def test_numbers_from_labels():
    assert prf_tnumbers._number("thm-3-5") == (3, 5)
    assert prf_tnumbers._number("lem-4-2") == (4, 2)
    assert prf_tnumbers._number("asm-a1") == ("A1",)
    assert prf_tnumbers._number("asm-decay") is None
    assert prf_tnumbers._number("thm-3") is None


def test_renumber_sets_t_numbers_and_leaves_others():
    env = _env([("def-2-1", "definition", False), ("thm-3-5", "theorem", False),
                ("asm-a6", "assumption", False), ("asm-decay", "assumption", True),
                ("other", "theorem", False)])
    changed = prf_tnumbers.renumber(None, env)
    nums = env.toc_fignumbers["book/theorems"]
    assert changed == ["book/theorems"]
    assert nums["theorem"] == {"thm-3-5": (3, 5), "other": (5,)}
    assert nums["definition"]["def-2-1"] == (2, 1)
    assert nums["assumption"] == {"asm-a6": ("A6",)}
    assert prf_tnumbers.renumber(None, env) == []          # idempotent


def test_renumber_skips_pages_outside_the_toc():
    env = _env([("thm-3-1", "theorem", False)])
    env.toc_fignumbers = {}
    assert prf_tnumbers.renumber(None, env) == []
