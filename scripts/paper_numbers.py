"""The paper's numbers that more than one script compares with: C. Heussinger, "Collapse of
columns of granular rods" (arXiv:2301.05596; shared/seed/collapse-of-columns-of-granular-rods.tex).
Section names are those of the paper. (scripts/reproduction.py holds the ones only it uses.)"""

# Table 1 ("Gravity-settled state within container"): l, phi0, phi_f, compaction; mu = 0.1, a = 3.
PAPER_TABLE1 = [
    (10, 0.42, 0.439, 0.045),
    (10, 0.41, 0.431, 0.051),
    (20, 0.24, 0.263, 0.096),
    (20, 0.23, 0.256, 0.11),
    (20, 0.22, 0.250, 0.14),
    (40, 0.10, 0.126, 0.26),
    (40, 0.09, 0.118, 0.31),
    (40, 0.08, 0.112, 0.40),
]
