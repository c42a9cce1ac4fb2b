"""flapper3d"""
