"""GA-Grasp (geometry-aware 6-DoF grasp detection): network, targets, training, detector."""
