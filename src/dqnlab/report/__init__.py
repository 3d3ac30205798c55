"""Reports of run folders and grid folders: statistics over seeds (``stats``), PNG figures (``plots``, Matplotlib's
Agg canvas) and a self-contained ``report.html`` (``html.write_report``). Matplotlib loads only with ``plots``."""
