"""Views of an episode: sumo-gui while it runs, a rerun recording, a PNG plot, and exports to SUMO's formats."""
