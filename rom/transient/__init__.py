"""The transient ROM: a scene assembled into arrays, integrated by the compiled kernel."""
