"""sievepack's post-processing: dump parsers (postproc.dumps), specimen metrics (postproc.metrics), plots (postproc.plots)."""
