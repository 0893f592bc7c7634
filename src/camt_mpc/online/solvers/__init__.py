"""online/solvers"""
