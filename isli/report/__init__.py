"""The report: figures and tables from the run index; `plots/` draws tables into files."""
