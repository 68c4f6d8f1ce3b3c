"""Is a path valid: segment validation (proven motion bounds, continuous checks), security
margins per transition, camera visibility along waypoints, and the independent dense
re-check of a plan file (``manip check-plan``)."""
