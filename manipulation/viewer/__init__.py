"""``manip view``: the problem, a plan or a run drawn in the browser with viser (an
optional dependency: ``pip install -e ".[viewer]"``), downstream of planning and
execution."""
