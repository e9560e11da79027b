"""What a person sees: figures (:mod:`.plots`, matplotlib), the drawn machine (:mod:`.scene`) and the
interactive offline view (:mod:`.view`, plotly, its page and script in ``assets/``).  Where left and right are
-- the face seen from the machine with +z to the right, 3-D plots drawn right-handed -- is stated once, in
:mod:`.face`, and every figure and the view use it.  Nothing here computes kinematics: everything is drawn
from results."""
