"""What every command-line tool shares: one-line errors, sweeps, progress, figures, reports."""
