"""wingbeat.studies: one runnable module per table or figure of the paper."""
