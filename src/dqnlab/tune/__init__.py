"""dqnlab tune: hyperparameter search on Optuna (Akiba et al. 2019), its study in a database, its trials ordinary
run folders. ``space`` reads and checks the search space file, ``trial`` runs one trial (sampling, pruning, its
value), ``study`` the database and its workers, ``search`` the command's two steps, ``outputs`` what the search
leaves beside the study."""
