"""Reports: run output files, figures, and the paper reproduction."""
