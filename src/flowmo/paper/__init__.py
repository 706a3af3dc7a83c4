"""The paper's build: its own numbers (``values``), this run's numbers and phrases as LaTeX macros
(``numbers``) and the PDF (``build``). Cheap to import: the modules import what they need themselves."""
