
'
domains/tiny
policies/tiny-a