# Thesis Table A.3: the runs of Table 4.2 over all checkpoints.
table: "A.3"
title: Multi-task success rate per task and κ, all checkpoints
kappa: [1, 10, 100]
models: [tptf, sptptf, transporter]
demos: [1, 10, 100, 1000]
aggregates: [all]
per_task: true
thesis: thesis/table-a.3.csv
