"""Physics cores of the NMS driver, steering system and vehicle.

Pure Python + numpy/scipy: no FMI, no files. The FMU wrappers in ``fmus_src/``
and the monolithic reference in ``cosim/nms/system/reference.py`` both call these cores.
Modules import each other relatively so that ``build_fmus.py`` can bundle the
package into each FMU under a build-unique name (interpretation H4).
"""
