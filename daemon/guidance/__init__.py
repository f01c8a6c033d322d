"""Resolution guidance: what a drone under a warning could do, and which of it resolves
every threat (issue 38). Pure, like the model: numpy in, advice out, time passed in.

`manoeuvres` turns each candidate manoeuvre (stop, climb, descend, turn, slow, continue)
into a predicted path in the model's own form (daemon.model.paths), after the operator's
reaction time and within the autopilot's limits; `conflicts` tests candidate paths against
the other drones' predicted paths and the site's zones with the model's exact pipeline."""
