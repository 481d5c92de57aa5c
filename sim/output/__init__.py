"""A run's files (``files``: ``write_run``), its plots (``plots``), page (``page``) and animation
(``animate``), and what the paper reports beside them (``paper``)."""
