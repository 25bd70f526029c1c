"""Control laws, planners and learners that sit on top of pinbiped."""
