"""fmpy co-simulation master for the NMS driver, steering system and vehicle FMUs.

Vocabulary after libcosim: a ``SystemStructure`` (instances and connections), ``Slave``
(one FMU instance), the fixed-step ``Execution`` (how time advances), ``manipulators``
(what changes inputs during a run) and ``observers`` (what watches it).
"""
