"""`cosim report`: running (build.py), Table 6 beside the thesis (table6.py), figures (figures.py), rendering (render.py)."""
