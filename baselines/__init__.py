"""Controllers and agents for FlexibleJoint-v0."""
