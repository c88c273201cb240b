"""The paper reproduction report: ``pkmsens reproduce --out DIR`` (see reproduce.py).

Modules: paper (the paper's values and captions, typed in, never used as results), analysis (all
computations, through the public pkmsens API), figures (matplotlib, Agg), statements (SPEC 5 items
1-9 checked, with verdicts), page (HTML and Markdown writers), reproduce (the command).
"""
