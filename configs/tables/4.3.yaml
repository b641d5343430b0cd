# Thesis Table 4.3: FLOPs, MACs, parameters, peak memory and size of every model, from
# `tptf complexity` (results/complexity/); no training runs.
table: "4.3"
title: Complexity of the models
complexity: true
