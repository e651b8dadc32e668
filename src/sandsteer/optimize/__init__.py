"""Optimisation on a sweep's results (SPEC §7): the selection of Algorithm 2 (select), the Pareto
front (pareto), the local refinement (refine), the FS-vs-DS comparison (compare), and the files
and figures a selection writes into a sweep folder (outputs, figures). Above sweep/, which it
reads; nothing below imports it."""
