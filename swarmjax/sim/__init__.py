"""The traced simulation: the model and its parameters, the MJX world, perception, the
controller, behaviours, measures, one trial and batches of trials. It imports no other layer."""
