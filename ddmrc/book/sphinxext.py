"""Sphinx extension: pages generated from reproduction records (:mod:`ddmrc.book.report`).

Add ``ddmrc.book.sphinxext`` to the Sphinx extensions (the book does, in ``book/_config.yml``).

Directives
----------
``reproduction-status``
    One row per item of ``book/data/REPRODUCTION.md`` (figure, table, example of T, P and B) with the
    published value, ours, the tolerance and the outcome (matches / differs, linked to the notebook
    section that explains it / not yet reproduced), read from the JSON files that
    :func:`ddmrc.book.report.record` writes while the notebooks run (``_build/reproduction``).
``reproduction-figures``
    Every figure saved with :func:`ddmrc.book.report.figure`, beside the description of the thesis's figure.

The pages that use these directives are read *last* (``env-before-read-docs``), after every notebook
has been executed in the same build, so the records are those of this build.  With execution off
(``make book-check``) they are those of the last run that wrote records (nbval or a book build);
the page says when the records were written.  A record whose item is not in REPRODUCTION.md, and a
notebook section label that does not exist, are build warnings (errors under ``-W``).
"""

from __future__ import annotations

import re
from pathlib import Path

from docutils import nodes
from docutils.parsers.rst import Directive
from sphinx.addnodes import pending_xref
from sphinx.util import logging

from . import report
from .precision import fmt

__all__ = ["setup", "renumber"]

logger = logging.getLogger(__name__)

GENERATED_DIRECTIVES = ("reproduction-status", "reproduction-figures")

STATUS_TEXT = {"matches": "✔ matches", "differs": "✘ differs", "missing": "– not yet reproduced"}


def _load(app):
    root = Path(app.srcdir)
    items = report.parse_items((root / report.ITEMS_FILE).read_text(encoding="utf-8"))
    sessions = report.load_records(root / app.config.ddmrc_report_dir)
    return items, sessions


def _doc_link(notebook, text=None):
    ref = pending_xref("", refdomain="std", reftype="doc", reftarget=f"/notebooks/{notebook}", refexplicit=True,
                       refwarn=True)
    ref += nodes.inline("", text or notebook)
    return ref


def _label_link(label, text):
    ref = pending_xref("", refdomain="std", reftype="ref", reftarget=label.lower(), refexplicit=True, refwarn=True)
    ref += nodes.inline("", text)
    return ref


def _table(headers, rows, widths, classes=()):
    table = nodes.table(classes=["ddmrc-report", *classes])
    tgroup = nodes.tgroup(cols=len(headers))
    table += tgroup
    for w in widths:
        tgroup += nodes.colspec(colwidth=w)
    thead = nodes.thead()
    tgroup += thead
    row = nodes.row()
    for h in headers:
        row += nodes.entry("", nodes.paragraph("", h))
    thead += row
    tbody = nodes.tbody()
    tgroup += tbody
    for cells in rows:
        row = nodes.row()
        for c in cells:
            entry = nodes.entry()
            if isinstance(c, nodes.Node):
                entry += c
            elif isinstance(c, list):
                for x in c:
                    entry += x
            else:
                entry += nodes.paragraph("", str(c))
            row += entry
        tbody += row
    return table


def _item_status(records):
    if not records:
        return "missing"
    return "matches" if all(r["matches"] for r in records) else "differs"


class _RecordsDirective(Directive):
    """A directive without content that reads book/data/REPRODUCTION.md and the notebooks' records."""

    has_content = False

    def records(self):
        """``(env, app, items, sessions)`` for the page being read (:func:`_load`)."""
        env = self.state.document.settings.env
        return (env, env.app, *_load(env.app))


class ReproductionStatus(_RecordsDirective):
    """The status table (see the module docstring)."""

    def run(self):
        env, app, items, sessions = self.records()
        known = {i["item"] for i in items}
        by_item = {}
        for s in sessions:
            for r in s["records"]:
                if r["item"] not in known:
                    logger.warning(f"reproduction record of notebook {s['notebook']!r} names item {r['item']!r}, "
                                   "which is not in book/data/REPRODUCTION.md", location=(env.docname, self.lineno))
                    continue
                by_item.setdefault(r["item"], []).append(r)
        counts = {"matches": 0, "differs": 0, "missing": 0}
        for i in items:
            counts[_item_status(by_item.get(i["item"], []))] += 1
        n_rec = sum(len(v) for v in by_item.values())
        n_match = sum(r["matches"] for v in by_item.values() for r in v)
        out = []
        summary = nodes.paragraph()
        summary += nodes.strong("", f"{len(items)} items")
        summary += nodes.Text(f" in REPRODUCTION.md: {counts['matches']} match, {counts['differs']} differ in at least "
                              f"one quantity, {counts['missing']} not yet reproduced; {n_match} of {n_rec} recorded "
                              f"quantities from {len(sessions)} notebooks match.")
        out.append(summary)
        if sessions:
            times = sorted(s.get("started", "") for s in sessions)
            out.append(nodes.paragraph("", f"Records written between {times[0][:19]} and {times[-1][:19]} UTC "
                                           f"(ddmrc {sessions[0].get('ddmrc_version', '?')})."))
        else:
            out.append(nodes.paragraph("", "No records found: no notebook has been run in this checkout yet "
                                           "(run `make book` or `make nbval`)."))
        sections = []
        for i in items:
            if not sections or sections[-1][0] != i["section"]:
                sections.append((i["section"], []))
            sections[-1][1].append(i)
        for title, its in sections:
            out.append(nodes.rubric("", title))
            rows = []
            for it in its:
                recs = by_item.get(it["item"], [])
                st = _item_status(recs)
                head = [nodes.paragraph("", "", nodes.strong("", it["item"])),
                        nodes.paragraph("", STATUS_TEXT[st], classes=[f"ddmrc-{st}"])]
                if recs:
                    head.append(nodes.paragraph("", f"{sum(r['matches'] for r in recs)} of {len(recs)} "
                                                    "quantities match"))
                if not recs:
                    rows.append([head, f"{it['source']}: {it['target']}", "–", "–", STATUS_TEXT["missing"], "–"])
                    continue
                for k, r in enumerate(recs):
                    unit = f" {r['unit']}" if r.get("unit") else ""
                    status = [nodes.paragraph("", STATUS_TEXT[r["status"]], classes=[f"ddmrc-{r['status']}"])]
                    if r.get("why"):
                        status.append(nodes.paragraph("", r["why"]))
                    where = nodes.paragraph()
                    if r.get("section"):
                        where += _label_link(r["section"], "explained here")
                        where += nodes.Text(" in ")
                    if r.get("notebook"):
                        where += _doc_link(r["notebook"])
                    quantity = nodes.paragraph("", "", nodes.emphasis("", r["quantity"]))
                    rows.append([head if k == 0 else "",
                                 [quantity, nodes.paragraph("", f"{r['source']}: {fmt(r['thesis'])}{unit}")],
                                 f"{fmt(r['ours'])}{unit}",
                                 [nodes.paragraph("", r["tolerance_text"]), nodes.paragraph("", r.get("detail", ""))],
                                 status, where])
            out.append(_table(["Item", "Published", "Ours", "Tolerance", "Outcome", "Notebook"], rows,
                              [14, 22, 12, 20, 22, 14]))
        return out


class ReproductionFigures(_RecordsDirective):
    """Figures side by side (see the module docstring)."""

    def run(self):
        env, app, items, sessions = self.records()
        order = {i["item"]: k for k, i in enumerate(items)}
        figs = [f for s in sessions for f in s.get("figures", [])]
        for f in figs:
            if f["item"] not in order:
                logger.warning(f"figure of notebook {f.get('notebook')!r} names item {f['item']!r}, which is not in "
                               "book/data/REPRODUCTION.md", location=(env.docname, self.lineno))
        figs = sorted((f for f in figs if f["item"] in order), key=lambda f: order[f["item"]])
        out = [nodes.paragraph("", f"{len(figs)} figures from {len(sessions)} notebooks; items of REPRODUCTION.md "
                                   "that are figures but have none here are drawn in their notebook without a "
                                   "record, or not yet reproduced (see the status page).")]
        rows = []
        rel = app.config.ddmrc_report_dir.strip("/")
        for f in figs:
            left = []
            if f.get("file"):
                left.append(nodes.image(uri=f"/{rel}/{f['file']}", alt=f.get("caption") or f["item"], width="100%"))
            if f.get("caption"):
                left.append(nodes.paragraph("", "", nodes.emphasis("", f["caption"])))
            right = [nodes.paragraph("", "", nodes.strong("", f"{f['thesis_figure']} ({f['item']})")),
                     nodes.paragraph("", f["description"])]
            if f.get("notebook"):
                p = nodes.paragraph("", "Notebook: ")
                p += _doc_link(f["notebook"])
                right.append(p)
            rows.append([left, right])
        if rows:
            out.append(_table(["Ours (computed at build time)", "The thesis's figure"], rows, [60, 40]))
        return out


def _read_generated_last(app, env, docnames):
    """Read the generated pages after every other page (notebooks are executed while being read)."""
    gen = []
    for d in list(docnames):
        path = Path(env.doc2path(d))
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError):
            continue
        if any(f"{{{name}}}" in text or f".. {name}::" in text for name in GENERATED_DIRECTIVES):
            docnames.remove(d)
            gen.append(d)
    docnames.extend(gen)


def _always_reread(app, env, added, changed, removed):
    """Generated pages depend on the records, which Sphinx does not track: always re-read them."""
    out = []
    for d in env.found_docs:
        try:
            text = Path(env.doc2path(d)).read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError):
            continue
        if any(f"{{{name}}}" in text for name in GENERATED_DIRECTIVES):
            out.append(d)
    return out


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
    """Number the labelled sphinx-proof results as T does (``env-get-updated``, after Sphinx's numbering).

    sphinx-proof numbers theorems, lemmas, ... in sequence (Theorem 1, 2, ...); the book refers to
    T's results by T's numbers, which their labels carry: ``thm-3-5`` -> Theorem 3.5, ``lem-4-1`` ->
    Lemma 4.1, ``def-2-1`` -> Definition 2.1 (any ``<prefix>-<chapter>-<number>``), ``asm-a1`` ->
    Assumption A1.  Headings and every ``{prf:ref}`` (also from notebooks) then read "Theorem 3.5".
    Results with other labels keep Sphinx's number; ``:nonumber:`` results are left alone.

    Parameters
    ----------
    app : sphinx.application.Sphinx
    env : sphinx.environment.BuildEnvironment

    Returns
    -------
    list of str
        The documents whose numbers changed (to be written again).

    Notes
    -----
    Not in T: book infrastructure (T's numbering of its own results).
    """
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
            logger.warning(f"'{label}' and '{seen[key]}' both become {countertype} "
                           f"{'.'.join(map(str, number))}; give one of them another label")
            continue
        seen[key] = label
        if numbers[label] != number:
            numbers[label] = number
            changed.add(doc)
    return sorted(changed)


def _dedupe_scripts(app, pagename, templatename, context, doctree):
    """Drop duplicated inline ``<script>`` blocks (a Sphinx 7 bug, fixed in Sphinx 8.2).

    Sphinx < 8.2 adds an inline script that an extension registers after the builder started (e.g.
    sphinx-thebe's ``const THEBE_JS_URL = ...``) twice, once with filename None and once with ''
    (sphinx-doc/sphinx#13402); Jupyter Book 1.x pins Sphinx 7, and the second ``const`` is an uncaught
    SyntaxError on every page (found by tools/browser_check.py).
    """
    scripts = context.get("script_files")
    if not isinstance(scripts, list):
        return
    seen, keep = set(), []
    for js in scripts:
        key = (getattr(js, "filename", js) or "", getattr(js, "priority", None),
               tuple(sorted(getattr(js, "attributes", {}).items())))
        if key not in seen:
            seen.add(key)
            keep.append(js)
    scripts[:] = keep


def setup(app):
    """Register the directives, the ``ddmrc_report_dir`` setting, the reading order and T's numbering.

    Parameters
    ----------
    app : sphinx.application.Sphinx

    Returns
    -------
    dict
        Extension metadata (not parallel-read safe: the generated pages must be read last).

    Notes
    -----
    Not in T: book infrastructure.  ``ddmrc_report_dir`` (default ``"_build/reproduction"``, relative
    to the source folder) is where :func:`ddmrc.book.report.start` writes by default.
    """
    app.setup_extension("sphinx_proof")
    app.connect("env-get-updated", renumber, priority=900)
    app.add_config_value("ddmrc_report_dir", "_build/reproduction", "env")
    app.add_directive("reproduction-status", ReproductionStatus)
    app.add_directive("reproduction-figures", ReproductionFigures)
    app.connect("env-before-read-docs", _read_generated_last)
    app.connect("env-get-outdated", _always_reread)
    app.connect("html-page-context", _dedupe_scripts)
    return {"version": "0.1", "parallel_read_safe": False, "parallel_write_safe": True}
