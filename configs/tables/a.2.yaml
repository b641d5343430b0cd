# Thesis Table A.2: the runs of Table 4.1 over all checkpoints.
table: "A.2"
title: Single-task success rate per task, all checkpoints
single_task: true
models: [tptf, sptptf, transporter]
demos: [1, 10, 100, 1000]
aggregates: [all]
per_task: true
thesis: thesis/table-a.2.csv
