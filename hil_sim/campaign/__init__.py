"""`scarab campaign SPEC --out DIR`: many seeded swarm runs on Dask distributed.

spec      the campaign file (groups of runs) and the runs it expands to
ports     one port block per concurrent run on a host (file locks)
guard     the process that owns one run: its process group, time limit, parent
run_task  what a Dask worker executes for one run: a guarded `scarab swarm`, one row
results   runs.csv: the rows, resume, pass/fail of a row
summary   summary.md and the plots
command   the command line, the Dask client (LocalCluster or a scheduler), progress

docs/campaigns.md is the user's page.
"""
