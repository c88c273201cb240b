"""The paper reproduction report: ``pkmsens reproduce --out DIR`` (reproduce.py).

Shared code (reusable by other reports): output (the report folder, written atomically; CSV/JSON
writers), page (document model -> Markdown -> HTML through markdown-it-py and a Jinja2 template),
plotting (matplotlib figures, PNG and/or SVG), captions (every figure's name, title and caption),
context (what the sections share), analysis (computations through the public API), paper (the
paper's values, typed in), checks (the statement checks).

One module per section in sections/. To add a section: write sections/NAME.py with ``ID``,
``TITLE`` (optionally ``SUBSECTIONS``) and ``build(ctx)`` that computes, draws with
``paths = ctx.figure(ID, number, ours, data, **caption_fields)`` (add the figure's entry to
captions.FIGURES) and ``plotting.<function>(paths, ...)``, and adds ``Table``s and paragraphs to
``ctx.sec(ID)``; then add the module to ``sections.PAGE`` (where it appears) and
``sections.BUILD`` (when it runs; after the sections whose ``ctx.data`` it reads).
"""
