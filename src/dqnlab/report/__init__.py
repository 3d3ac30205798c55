"""Reports of run, grid and population folders: statistics over seeds (``stats``), PNG figures (``plots``,
Matplotlib's Agg canvas) and a self-contained ``report.html`` (``html.write_report``; the page's pieces in
``page``, a population's page in ``population``). Matplotlib loads only with ``plots``."""
