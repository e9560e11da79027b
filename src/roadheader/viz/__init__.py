"""What a person sees: figures (:mod:`.plots`, matplotlib), the drawn machine (:mod:`.scene`) and the
interactive offline view (:mod:`.view`, plotly, its page and script in ``assets/``).  Nothing here computes
kinematics: everything is drawn from results."""
