"""Contact models: how the objects push on each other through the external edges.

A contact model decides three things, and only these (the rest of a round is the same for all):

* which external edges exist for the current correspondences, and their output function
  (the object engine's view: one edge object per directed pair);
* the force the external edges put on every node, on whole arrays (the vectorised engine's view);
* the correction step after collision detection (section 2.9's "add half the depth", or its
  replacement).

Built in: :class:`~dynnet.contact.transmitted.TransmittedContact` (the paper, section 2.11) and
:class:`~dynnet.contact.force.ForceContact` (contact forces carried as node state, the converging
mode). A new model is one new module with the same methods, registered in :data:`CONTACT_MODELS`.
"""

from dynnet.contact.force import ForceContact
from dynnet.contact.transmitted import TransmittedContact

CONTACT_MODELS = {"transmitted": TransmittedContact, "force": ForceContact}

__all__ = ["CONTACT_MODELS", "ForceContact", "TransmittedContact"]
