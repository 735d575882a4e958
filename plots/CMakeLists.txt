# plots: filled in by its issue
