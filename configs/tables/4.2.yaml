# Thesis Table 4.2: one model per κ and demonstration count trained on all tasks with S(Φ, κ),
# scored per task over the last four checkpoints. Shares its runs with Table A.3.
table: "4.2"
title: Multi-task success rate per task and κ, last four checkpoints (L4)
kappa: [1, 10, 100]
models: [tptf, sptptf, transporter]
demos: [1, 10, 100, 1000]
aggregates: [l4]
per_task: true
thesis: thesis/table-4.2.csv
