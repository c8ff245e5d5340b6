"""How a multi-rank LIGGGHTS run starts: the MPI launchers and the environment that picks one.

The launcher profile (:class:`liggghts_drum.liggghts.launcher.Launcher`) reads these, the SLURM
scripts (:mod:`liggghts_drum.sweep.slurm`) export them and the CLI offers them as choices. They are
kept apart from the launcher so that building the command-line parser imports nothing heavy.
"""

#: The MPI launchers a multi-rank point can start under: ``mpirun``, or ``srun`` inside a SLURM job.
MPI_LAUNCHERS = ("mpirun", "srun")
#: The environment variable naming the MPI launcher (``mpirun`` | ``srun``) when a Launcher names none.
MPI_ENV = "LIGGGHTS_DRUM_MPI"
#: srun's MPI plugin for a multi-rank point (``srun --mpi=...``), and its default.
SRUN_MPI_ENV, SRUN_MPI_DEFAULT = "LIGGGHTS_DRUM_SRUN_MPI", "pmix"
