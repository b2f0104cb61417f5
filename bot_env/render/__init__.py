"""Drawing: propagation diagrams, episode figures from records, GIF animations."""
