// Formulas typeset offline by the KaTeX bundled in docs/javascripts/katex/ (MIT, see its LICENSE): the
// pymdownx.arithmatex (generic) output, \( \) inline and \[ \] display, on every page load (instant navigation).
function pkmsensTypeset(root) {
  renderMathInElement(root, {
    delimiters: [
      { left: "\\[", right: "\\]", display: true },
      { left: "\\(", right: "\\)", display: false },
    ],
    throwOnError: false,
  });
}
if (typeof document$ !== "undefined") {
  document$.subscribe(({ body }) => {
    document.querySelectorAll(".arithmatex").forEach((el) => pkmsensTypeset(el));
  });
} else {
  document.addEventListener("DOMContentLoaded", () => {
    document.querySelectorAll(".arithmatex").forEach((el) => pkmsensTypeset(el));
  });
}
