"""Pages that put analyses and figures together: Markdown written atomically into a folder.

- :mod:`~lineanalog.reports.validation`: the page of ``lineanalog validate``;
- :mod:`~lineanalog.reports.comparison`: the page of ``lineanalog compare``.

May import every layer but :mod:`lineanalog.commands`.
"""
