# Thesis Table 4.1: single-task success rates per task and demonstration count, over the last
# four checkpoints. Shares its runs with Table A.2 (same cells over all checkpoints).
table: "4.1"
title: Single-task success rate per task, last four checkpoints (L4)
single_task: true
models: [tptf, sptptf, transporter]
demos: [1, 10, 100, 1000]
aggregates: [l4]
per_task: true
thesis: thesis/table-4.1.csv
