"""The FMI room: FMUs as plants, through fmpy and ctypes.

Modules, from the bottom up (each imports only those above it, ``testbench.core`` and fmpy;
``build`` also ``models``; ``integrators`` and ``protocol`` nothing of FMI):

- ``protocol``: ``fmu_info(plant)``, the one test of "does this plant run an FMU?".
- ``binding``: the FMI functions of CS and ME, FMI 2 and 3, declared once (``FmiBinding``).
- ``log``: where an instance's log messages go.
- ``description``: reading, checking and describing an FMU file; signal/parameter checks.
- ``me_settings`` / ``options``: ``MeSolverSettings``; ``FmuOptions``, how to open a plant.
- ``instance``: ``FmuInstance``, the life cycle both plants share.
- ``cs_plant``: ``FmuPlant`` (Co-Simulation).
- ``integrators``: RK4 kernels and CVODE, free of FMI.
- ``me_integration`` / ``me_plant``: ``FmuMePlant`` (Model Exchange) and its segment
  integration; the plant itself does the event iteration.
- ``chooser``: ``open_fmu_plant``, Co-Simulation or Model Exchange.
- ``pool``: ``PlantPool``, plants kept open between runs of one process.
- ``controller_block``: ``FmuBlock``, a Co-Simulation FMU as a discrete block (a controller
  FMU, ``--ctrl file.fmu``); it steps an ``FmuPlant``.
- ``build``: compiling FMU C sources (built-in models, source FMUs).
"""
