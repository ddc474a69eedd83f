# Follows the initial Dijkstra path, switching to the next view on convergence to the current.
name: static
