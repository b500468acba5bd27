"""Scale-out on Ray (DESIGN.md section 7): sweeps of evaluation episodes, training seeds and
baseline gains as Ray tasks. ``ray`` is the optional ``scale`` extra, imported lazily: nothing
here imports it at module level."""
