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

# "Transition ...": threshold f = 0.3 defines mu_c (dotted line of Fig. 4).
PAPER_THRESHOLD = 0.3
# Fig. 11 caption: intermediate time t = 1000, late time t = 20000 after the walls are removed.
PAPER_T_INTERMEDIATE = 1000.0
PAPER_T_LATE = 20000.0
# Fig. 11 panels: mu = 0.08, 0.07, 0.06 close to mu_c(l = 40).
PAPER_FIG11_MU = (0.08, 0.07, 0.06)
# Figs. 2, 3 and "Gravity-settled state": l = 40 stands at mu = 0.1, collapses at mu = 0.04;
# l = 20 collapses at mu = 0.1 and needs mu = 0.4 to stand (a = 3).
PAPER_L40_STANDS_MU = 0.1
PAPER_L40_COLLAPSES_MU = 0.04
PAPER_L20_COLLAPSES_MU = 0.1
PAPER_L20_STANDS_MU = 0.4
# "Gravity-settled state" (after Fig. 6): order parameter 1 - 3<cos^2 theta> = 0.2 for the l = 40
# column of Fig. 2A; all other systems, in particular shorter rods, smaller.
PAPER_ORDER_L40 = 0.2
# Text after Fig. 7: towards the upper end approx. 7 - 7.5 side contacts per rod for every l;
# minimal 6 - 6.5 in isotropically jammed frictional packings (PRE 103, 052903).
PAPER_SIDE_TOP = (7.0, 7.5)
PAPER_SIDE_JAMMED = (6.0, 6.5)
# Conclusion: "only every second rod has on average an end contact when l = 40, while rods with
# l = 20 have one contact per rod on average"; text after Fig. 7: end contacts ~ 1/l.
PAPER_END_PER_ROD = {20: 1.0, 40: 0.5}
