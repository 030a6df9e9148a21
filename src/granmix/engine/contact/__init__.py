"""Contact laws: sub-models (normal, damping, tangential, rolling), their composition, compile."""

from granmix.engine.contact.law import (
    CompiledLaw,
    ContactLaw,
    compile_contact_law,
    normal_stiffness,
)

__all__ = ["CompiledLaw", "ContactLaw", "compile_contact_law", "normal_stiffness"]
